// The RfidReader driver against the simulated reader, over the pseudo-terminal (serial,
// standard frames) and over loopback TCP (advanced frames) in one process; fault injection;
// the USB "no device" path.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <numeric>
#include <set>

#include "rfid_test_scene.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/rfid/rfid_reader.hpp"
#include "tlsbim/devices/rfid/serial_transport.hpp"
#include "tlsbim/devices/rfid/tcp_transport.hpp"
#include "tlsbim/devices/rfid/usb_transport.hpp"
#include "tlsbim/simulators/rfid/iso_host_responder.hpp"
#include "tlsbim/simulators/rfid/rfid_simulator.hpp"

namespace tlsbim {
namespace {

using namespace std::chrono_literals;
using dev::DeviceErrc;
using dev::rfid::RfidReader;
using dev::rfid::RfidReaderConfig;
using dev::rfid::RfidTransport;

std::set<std::string> ids(const std::vector<dev::rfid::TagRead>& tags) {
  std::set<std::string> out;
  for (const auto& t : tags) out.insert(t.id);
  return out;
}

class RfidDriver : public ::testing::Test {
 protected:
  void SetUp() override {
    sim::RfidSimulatorConfig cfg;
    cfg.field.detection_softness_m = 0.1;
    cfg.page_size = 8;
    auto s = sim::RfidSimulator::start(rfid_test::scene(), world_, cfg);
    ASSERT_TRUE(s.ok()) << s.error().message;
    sim_ = std::move(*s);
    ASSERT_FALSE(sim_->pty_path().empty());
    ASSERT_NE(sim_->tcp_port(), 0);
    auto serial = dev::rfid::SerialTransport::open({.path = sim_->pty_path()});
    ASSERT_TRUE(serial.ok()) << serial.error().message;
    serial_ = std::move(*serial);
    auto tcp = dev::rfid::TcpTransport::connect({.host = "127.0.0.1", .port = sim_->tcp_port()});
    ASSERT_TRUE(tcp.ok()) << tcp.error().message;
    tcp_ = std::move(*tcp);
  }
  std::vector<std::pair<std::string, RfidTransport*>> transports() { return {{"pty", serial_.get()}, {"tcp", tcp_.get()}}; }
  static RfidReaderConfig fast() {
    RfidReaderConfig c;
    c.timeout = 200ms;
    return c;
  }
  void place(double x, double y) { world_.set_T_world_base(pose_from_xyz_yaw(x, y, 0.0, 0.0)); }

  sim::WorldState world_;
  std::unique_ptr<sim::RfidSimulator> sim_;
  std::unique_ptr<dev::rfid::SerialTransport> serial_;
  std::unique_ptr<dev::rfid::TcpTransport> tcp_;
};

TEST_F(RfidDriver, ReaderInfoOverPtyAndTcp) {
  for (auto [name, t] : transports()) {
    RfidReader reader(*t, fast());
    auto info = reader.reader_info();
    ASSERT_TRUE(info.ok()) << name << ": " << info.error().message;
    EXPECT_EQ(info->sw_rev, 0x0310) << name;
    EXPECT_EQ(info->rx_buf, 1024) << name;
  }
  EXPECT_EQ(serial_->frame_kind(), dev::rfid::FrameKind::standard);
  EXPECT_EQ(tcp_->frame_kind(), dev::rfid::FrameKind::advanced);
}

TEST_F(RfidDriver, InventoryReadsTheFurnitureNextToTheRobot) {
  place(1.5, 2.0);  // beside table T1 and chair C1
  for (auto [name, t] : transports()) {
    RfidReader reader(*t, fast());
    for (int round = 0; round < 3; ++round) {
      auto tags = reader.inventory();
      ASSERT_TRUE(tags.ok()) << name << ": " << tags.error().message;
      EXPECT_EQ(ids(*tags), (std::set<std::string>{rfid_test::kTable, rfid_test::kChair})) << name;
      for (const auto& tag : *tags) {
        ASSERT_TRUE(tag.rssi_dbm.has_value());
        EXPECT_GT(*tag.rssi_dbm, -60.0);
        EXPECT_LT(*tag.rssi_dbm, -25.0);
        EXPECT_EQ(tag.antenna, 1);
        EXPECT_EQ(tag.tr_type, dev::rfid::kTrTypeEpcGen2);
      }
    }
  }
}

TEST_F(RfidDriver, InventoryFollowsMorePages) {
  place(6.8, 0.6);  // among the kitchen's 24 baskets: three pages of 8
  std::set<std::string> grid;
  for (int i = 0; i < rfid_test::kGridTags; ++i) grid.insert(rfid_test::grid_tag(i));
  for (auto [name, t] : transports()) {
    const auto before = sim_->answers_sent();
    RfidReader reader(*t, fast());
    auto tags = reader.inventory();
    ASSERT_TRUE(tags.ok()) << name << ": " << tags.error().message;
    EXPECT_EQ(ids(*tags), grid) << name;
    EXPECT_EQ(tags->size(), grid.size()) << name;
    EXPECT_EQ(sim_->answers_sent() - before, 3u) << name;
  }
}

TEST_F(RfidDriver, TagBehindWallReadSometimesAndWeaker) {
  place(4.82, 3.6);  // basket B1 beside the robot, basket BW behind the wall
  RfidReader reader(*tcp_, fast());
  std::map<std::string, std::vector<double>> rssi;
  const int rounds = 40;
  for (int i = 0; i < rounds; ++i) {
    auto tags = reader.inventory();
    ASSERT_TRUE(tags.ok()) << tags.error().message;
    for (const auto& tag : *tags) rssi[tag.id].push_back(*tag.rssi_dbm);
  }
  const auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()); };
  ASSERT_EQ(rssi[rfid_test::kFarBasket].size(), static_cast<std::size_t>(rounds));  // B1 is 0.22 m away: always
  const auto behind = rssi[rfid_test::kBehindWall].size();
  EXPECT_GT(behind, 0u);
  EXPECT_LT(behind, static_cast<std::size_t>(rounds));
  if (behind > 0) {
    EXPECT_LT(mean(rssi[rfid_test::kBehindWall]), mean(rssi[rfid_test::kFarBasket]) - 15.0);
  }
}

TEST_F(RfidDriver, CorruptCrcRetriedThenClearError) {
  place(1.5, 2.0);
  RfidReader reader(*serial_, fast());
  sim_->set_faults({.corrupt_next = 2});
  auto ok = reader.inventory();
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(ok->size(), 2u);
  sim_->set_faults({.corrupt_next = 3});
  auto bad = reader.inventory();
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, make_error_code(DeviceErrc::bad_frame));
  EXPECT_NE(bad.error().message.find(sim_->pty_path()), std::string::npos) << bad.error().message;
  EXPECT_NE(bad.error().message.find("3 attempts"), std::string::npos) << bad.error().message;
  EXPECT_NE(bad.error().message.find("CRC mismatch"), std::string::npos) << bad.error().message;
  auto again = reader.inventory();  // the reader recovers
  EXPECT_TRUE(again.ok());
}

TEST_F(RfidDriver, BrokenPageRestartsThePagedInventory) {
  place(6.8, 0.6);
  for (auto [name, t] : transports()) {
    RfidReader reader(*t, fast());
    const auto before = sim_->answers_sent();
    sim_->set_faults({.corrupt_next = 1, .clean_first = 1});  // page 2 of 3 broken
    auto tags = reader.inventory();
    ASSERT_TRUE(tags.ok()) << name << ": " << tags.error().message;
    EXPECT_EQ(tags->size(), static_cast<std::size_t>(rfid_test::kGridTags)) << name;
    EXPECT_EQ(sim_->answers_sent() - before, 5u) << name;  // 2 pages, then 3 from the start
  }
}

TEST_F(RfidDriver, TruncatedFramesRetriedThenClearError) {
  place(1.5, 2.0);
  for (auto [name, t] : transports()) {
    RfidReader reader(*t, fast());
    sim_->set_faults({.truncate_next = 1});
    auto ok = reader.reader_info();
    EXPECT_TRUE(ok.ok()) << name << ": " << ok.error().message;
    sim_->set_faults({.truncate_next = 3});
    auto bad = reader.inventory();
    ASSERT_FALSE(bad.ok()) << name;
    EXPECT_EQ(bad.error().code, make_error_code(DeviceErrc::bad_frame)) << name;
    EXPECT_NE(bad.error().message.find(t->endpoint()), std::string::npos) << bad.error().message;
    sim_->set_faults({});
  }
}

TEST_F(RfidDriver, SilentReaderTimesOut) {
  place(1.5, 2.0);
  sim_->set_faults({.silent = true});
  for (auto [name, t] : transports()) {
    RfidReader reader(*t, fast());
    const auto start = std::chrono::steady_clock::now();
    auto r = reader.inventory();
    const auto took = std::chrono::steady_clock::now() - start;
    ASSERT_FALSE(r.ok()) << name;
    EXPECT_EQ(r.error().code, make_error_code(DeviceErrc::timeout)) << name;
    EXPECT_NE(r.error().message.find(t->endpoint()), std::string::npos) << r.error().message;
    EXPECT_LT(took, 2s) << name;  // one timeout, not retried into minutes
    EXPECT_EQ(r.error().message, "RFID reader at " + t->endpoint() +
                                     ": inventory failed after 1 attempt: did not answer in time (is it powered and on this port?)");
  }
  sim_->set_faults({});
  RfidReader reader(*serial_, fast());
  EXPECT_TRUE(reader.inventory().ok());  // answers again once it speaks
}

TEST_F(RfidDriver, GarbageBytesNeverCrash) {
  place(6.8, 0.6);
  sim_->set_faults({.corrupt_crc = 0.1, .truncate = 0.1, .garbage = 0.3});
  for (auto [name, t] : transports()) {
    RfidReaderConfig cfg = fast();
    cfg.attempts = 2;
    RfidReader reader(*t, cfg);
    int ok = 0;
    for (int i = 0; i < 15; ++i) {
      auto r = reader.inventory();
      if (r.ok()) {
        ++ok;
        for (const auto& tag : *r) EXPECT_EQ(tag.id.size(), 24u);  // only real EPCs get through
      } else {
        EXPECT_TRUE(dev::rfid::is_retryable(r.error())) << name << ": " << r.error().message;
      }
    }
    EXPECT_GT(ok, 0) << name;
  }
  sim_->set_faults({.garbage_next = 2});
  RfidReader reader(*serial_, fast());
  auto r = reader.reader_info();
  EXPECT_TRUE(r.ok()) << r.error().message;
}

TEST_F(RfidDriver, TcpReconnectsAfterTheLinkDrops) {
  place(1.5, 2.0);
  RfidReader reader(*tcp_, fast());
  ASSERT_TRUE(reader.inventory().ok());
  sim_->set_faults({.disconnect_next = 1});  // the reader drops the connection once
  auto tags = reader.inventory();
  ASSERT_TRUE(tags.ok()) << tags.error().message;
  EXPECT_EQ(tags->size(), 2u);
  sim_->set_faults({.disconnect_next = 100});  // ... and then keeps dropping it
  auto down = reader.inventory();
  ASSERT_FALSE(down.ok());
  EXPECT_EQ(down.error().code, make_error_code(DeviceErrc::disconnected)) << down.error().message;
  EXPECT_NE(down.error().message.find("tcp 127.0.0.1:"), std::string::npos) << down.error().message;
}

TEST(RfidUsb, NoDeviceIsAClearError) {
  dev::rfid::UsbConfig cfg;
  cfg.vendor_id = 0xFFFE;  // no such vendor
  cfg.product_id = 0xFFFD;
  auto usb = dev::rfid::UsbTransport::open(cfg);
  ASSERT_FALSE(usb.ok());
  EXPECT_EQ(usb.error().code, make_error_code(DeviceErrc::not_available));
  EXPECT_NE(usb.error().message.find("usb fffe:fffd"), std::string::npos) << usb.error().message;
}

TEST(RfidSerial, MissingPortIsNotAvailable) {
  auto s = dev::rfid::SerialTransport::open({.path = "/dev/tlsbim-no-such-tty"});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, make_error_code(DeviceErrc::not_available));
  EXPECT_NE(s.error().message.find("/dev/tlsbim-no-such-tty"), std::string::npos);
}

TEST(RfidTcp, RefusedConnectionIsNotAvailable) {
  sim::WorldState world;
  sim::RfidSimulatorConfig cfg;
  cfg.serve_pty = false;
  auto s = sim::RfidSimulator::start(rfid_test::scene(), world, cfg);
  ASSERT_TRUE(s.ok());
  const auto port = (*s)->tcp_port();
  s->reset();  // the port is free again, nothing listens
  auto t = dev::rfid::TcpTransport::connect({.host = "127.0.0.1", .port = port, .reconnect_attempts = 1});
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().code, make_error_code(DeviceErrc::not_available)) << t.error().message;
}

// The transport's back-off between reconnect attempts waits on the clock it is given: on a
// virtual one a reader that went away costs exactly the policy's delays (100 + 200 ms for
// three attempts) and no wall-clock time.
TEST(RfidTcp, ReconnectBackOffWaitsOnTheInjectedClock) {
  sim::WorldState world;
  sim::RfidSimulatorConfig cfg;
  cfg.serve_pty = false;
  auto s = sim::RfidSimulator::start(rfid_test::scene(), world, cfg);
  ASSERT_TRUE(s.ok());
  VirtualClock clock;
  dev::rfid::TcpConfig tc;
  tc.port = (*s)->tcp_port();
  tc.reconnect_attempts = 3;
  tc.reconnect_backoff = {std::chrono::milliseconds(100), std::chrono::milliseconds(1000)};
  tc.clock = &clock;
  auto t = dev::rfid::TcpTransport::connect(tc);
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(clock.elapsed(), Clock::duration::zero());
  s->reset();  // the reader goes away
  auto request = dev::rfid::encode_frame(dev::rfid::make_reader_info_request(dev::rfid::kBroadcastAddress, (*t)->frame_kind()));
  ASSERT_TRUE(request.ok());
  auto answer = (*t)->transact(*request, std::chrono::milliseconds(300));
  ASSERT_FALSE(answer.ok());
  EXPECT_EQ(clock.elapsed(), std::chrono::milliseconds(300)) << answer.error().message;
}

// The simulated reader's protocol side without I/O, byte for byte: 20 tags page out as 8, 8
// and 4 data sets (0x94 "more data" twice); a frame with a broken CRC and one for another
// address get no answer; an incomplete frame waits in the buffer.
TEST(IsoHostResponder, PagesAnInventoryAndStaysSilentOnBrokenFrames) {
  namespace rfid = dev::rfid;
  sim::IsoHostResponder responder(0x00, sim::RfidSimulatorConfig{}.info, 8, [] {
    std::vector<rfid::Transponder> tags(20);
    for (std::size_t i = 0; i < tags.size(); ++i) {
      tags[i].id = rfid::Bytes(12, static_cast<std::uint8_t>(i));
      tags[i].antennas.push_back({1, 50});
    }
    return tags;
  });
  const auto bytes = [](const rfid::Frame& f) { return *rfid::encode_frame(f); };
  rfid::Bytes in = bytes(rfid::make_inventory_request({false, 0x01}, rfid::kBroadcastAddress, rfid::FrameKind::advanced));
  for (bool more : {true, true}) {
    const rfid::Bytes next = bytes(rfid::make_inventory_request({more, 0x01}, rfid::kBroadcastAddress, rfid::FrameKind::advanced));
    in.insert(in.end(), next.begin(), next.end());
  }
  const auto answers = responder.serve(in);
  ASSERT_EQ(answers.size(), 3u);
  EXPECT_TRUE(in.empty());
  const std::vector<std::pair<std::size_t, std::uint8_t>> expected = {{8, rfid::status::more_data}, {8, rfid::status::more_data}, {4, rfid::status::ok}};
  for (std::size_t k = 0; k < answers.size(); ++k) {
    auto frame = rfid::decode_frame(answers[k]);
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    auto page = rfid::parse_inventory_response(*frame, true);
    ASSERT_TRUE(page.ok()) << page.error().message;
    EXPECT_EQ(page->transponders.size(), expected[k].first) << "page " << k;
    EXPECT_EQ(page->status, expected[k].second) << "page " << k;
  }
  rfid::Bytes broken = bytes(rfid::make_reader_info_request(rfid::kBroadcastAddress, rfid::FrameKind::standard));
  broken.back() ^= 0xFF;  // CRC
  const rfid::Bytes elsewhere = bytes(rfid::make_reader_info_request(0x07, rfid::FrameKind::standard));
  broken.insert(broken.end(), elsewhere.begin(), elsewhere.end());
  const rfid::Bytes whole = bytes(rfid::make_reader_info_request(0x00, rfid::FrameKind::standard));
  broken.insert(broken.end(), whole.begin(), whole.end() - 1);  // all but its last byte
  EXPECT_TRUE(responder.serve(broken).empty());
  EXPECT_EQ(broken.size(), whole.size() - 1) << "the incomplete frame waits";
  broken.push_back(whole.back());
  EXPECT_EQ(responder.serve(broken).size(), 1u);
}

}  // namespace
}  // namespace tlsbim
