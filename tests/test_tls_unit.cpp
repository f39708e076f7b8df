// The TLS unit driver against the simulated unit on loopback: identity, program, scan and a
// download identical to the same ray-cast scan done directly; blocks streamed while the scan
// is still running (a stalled scan makes "still running" certain, not a matter of timing); a
// cut data stream resumed with no point lost or duplicated, also mid-scan; Modbus exceptions;
// a lost Modbus link; garbage on the stream.
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <future>
#include <thread>

#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/tls/register_map.hpp"
#include "tlsbim/devices/tls/stream_codec.hpp"
#include "tlsbim/devices/tls/tcp_socket.hpp"
#include "tlsbim/devices/tls/tls_unit.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/scene/scene_mesh.hpp"
#include "tlsbim/simulators/tls/tls_unit_simulator.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace tlsbim::dev::tls {
namespace {

using namespace std::chrono_literals;

const char* kBoxRoom = R"(scene: tls-unit-box
scanner: {height: 1.3, mixed_pixels: true}
rooms:
  - {id: box, floor: 0, ceiling: 2.6, outline: [[0,0], [6,0], [6,4], [0,4]]}
stations: [[2.0, 1.5]]
)";

constexpr std::uint64_t kSeed = 17;
const TlsProgram kProgram{2.0, 2.0, -60.0, 90.0, 30.0};

class TlsUnitTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto parsed = sim::parse_scene(kBoxRoom, "tls-unit-box");
    ASSERT_TRUE(parsed.ok()) << parsed.error().message;
    scene_ = parsed.value();
    mesh_ = sim::build_scene_mesh(scene_);
    world_.set_T_world_base(pose_from_xyz_yaw(2.0, 1.5, 0.0, 0.4));
    sim::TlsUnitSimulatorConfig config;
    config.scanner = scene_.scanner;
    config.seed = kSeed;
    config.points_per_block = 256;
    config.threads = 2;  // rows finish out of order and wait for their predecessors, on any machine
    auto started = sim::TlsUnitSimulator::start(mesh_, world_, config);
    ASSERT_TRUE(started.ok()) << started.error().message;
    simulator_ = std::move(started).value();
    ASSERT_NE(simulator_->modbus_port(), 0);
    TlsUnitConfig unit_config;
    unit_config.reconnect_backoff = {5ms, 40ms};
    auto connected = TlsUnit::connect("127.0.0.1", simulator_->modbus_port(), unit_config);
    ASSERT_TRUE(connected.ok()) << connected.error().message;
    unit_ = std::move(connected).value();
  }

  // The same scan done directly with the ray caster at the robot's true pose, with the noise
  // of the unit's scan `scan_id`.
  PointCloud direct_scan(std::uint16_t scan_id) const {
    sim::ScannerModel model = scene_.scanner;
    model.horizontal_step_deg = kProgram.horizontal_step_deg;
    model.vertical_step_deg = kProgram.vertical_step_deg;
    model.vertical_fov_min_deg = kProgram.vertical_fov_min_deg;
    model.vertical_fov_max_deg = kProgram.vertical_fov_max_deg;
    model.max_range = kProgram.max_range_m;
    auto simulator = sim::TlsSimulator::create(mesh_, model);
    EXPECT_TRUE(simulator.ok());
    sim::ScanOptions options;
    options.seed = sim::unit_scan_seed(kSeed, scan_id);
    return simulator.value()->scan(world_.T_world_base() * sim::T_base_scanner(model), options);
  }

  std::uint16_t scan() {
    EXPECT_TRUE(unit_->set_program(kProgram).ok());
    auto id = unit_->start_scan();
    EXPECT_TRUE(id.ok()) << id.error().message;
    return id.ok() ? *id : 0;
  }

  // Polls the state until it equals `wanted` or the timeout passes.
  bool wait_for_state(TlsState wanted, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      auto s = unit_->state();
      if (s.ok() && *s == wanted) return true;
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(2ms);
    }
  }

  // Polls `done` (an observable of the unit, not a clock) until it holds or the timeout passes.
  static bool wait_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!done()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(1ms);
    }
    return true;
  }

  // A second Modbus client, for watching the unit while unit_ is busy downloading (the driver
  // is one caller at a time; the unit serves each connection with its own context).
  std::unique_ptr<TlsUnit> observer() const {
    auto connected = TlsUnit::connect("127.0.0.1", simulator_->modbus_port());
    EXPECT_TRUE(connected.ok()) << connected.error().message;
    return connected.ok() ? std::move(connected).value() : nullptr;
  }

  // While the scan is held: waits until the data stream has sent every block that exists
  // (blocks_sent counts whole data frames since `sent_before`) and returns the status then.
  TlsStatus wait_until_held_blocks_sent(TlsUnit& watcher, std::uint64_t sent_before) const {
    TlsStatus seen;
    const bool caught_up = wait_until(
        [&] {
          auto s = watcher.status();
          if (!s.ok()) return false;
          seen = *s;
          return seen.block_count > 0 && simulator_->blocks_sent() - sent_before >= seen.block_count;
        },
        10s);
    EXPECT_TRUE(caught_up) << "blocks sent " << simulator_->blocks_sent() - sent_before << ", block count "
                           << seen.block_count;
    return seen;
  }

  static void expect_same_points(const PointCloud& got, const PointCloud& expected) {
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got.points[i], expected.points[i]) << "point " << i;
      ASSERT_EQ(got.intensity[i], expected.intensity[i]) << "point " << i;
    }
  }

  sim::Scene scene_;
  TriangleMesh mesh_;
  sim::WorldState world_;
  std::unique_ptr<sim::TlsUnitSimulator> simulator_;
  std::unique_ptr<TlsUnit> unit_;
};

// The unit over links its caller owns (tls_links.hpp), as the robot base takes its CAN channel:
// a link that fails every third request on the wire (and closes, as a real one does) is
// reconnected by the driver, and the scan comes through whole over the injected connector.
class FlakyLink final : public ModbusLink {
 public:
  explicit FlakyLink(ModbusLink& real) : real_(real) {}
  Status open() override { return real_.open(); }
  bool is_open() const override { return real_.is_open() && !dropped_; }
  Status read_input_registers(int first, std::span<std::uint16_t> out) override { return maybe([&] { return real_.read_input_registers(first, out); }); }
  Status read_holding_registers(int first, std::span<std::uint16_t> out) override {
    return maybe([&] { return real_.read_holding_registers(first, out); });
  }
  Status write_registers(int first, std::span<const std::uint16_t> values) override {
    return maybe([&] { return real_.write_registers(first, values); });
  }
  Status write_coil(int address, bool on) override { return maybe([&] { return real_.write_coil(address, on); }); }
  std::string endpoint() const override { return "flaky " + real_.endpoint(); }
  int requests = 0, dropped = 0;

 private:
  template <class Op>
  Status maybe(Op op) {
    dropped_ = false;
    if (++requests % 3 == 0) {
      ++dropped;
      dropped_ = true;  // as if the reply never came: the link is closed
      return dev::device_error(dev::DeviceErrc::timeout, endpoint() + ": no reply");
    }
    return op();
  }
  ModbusLink& real_;
  bool dropped_ = false;
};

class CountingConnector final : public StreamConnector {
 public:
  explicit CountingConnector(StreamConnector& real) : real_(real) {}
  Result<TcpSocket> connect(std::uint16_t port, std::chrono::milliseconds timeout) override {
    ++connects;
    return real_.connect(port, timeout);
  }
  std::string host() const override { return real_.host(); }
  int connects = 0;

 private:
  StreamConnector& real_;
};

TEST_F(TlsUnitTest, RunsOverLinksItsCallerOwnsAndReconnectsAFailingOne) {
  const auto modbus = modbus_tcp_link("127.0.0.1", simulator_->modbus_port(), 1000ms, 500ms);
  const auto stream = tcp_stream_connector("127.0.0.1");
  FlakyLink flaky(*modbus);
  CountingConnector counting(*stream);
  TlsUnitConfig config;
  config.reconnect_backoff = {1ms, 4ms};
  const auto unit = TlsUnit::over(flaky, counting, config);
  auto identity = unit->identify();
  ASSERT_TRUE(identity.ok()) << identity.error().message;
  ASSERT_TRUE(unit->set_program(kProgram).ok());
  auto id = unit->start_scan();
  ASSERT_TRUE(id.ok()) << id.error().message;
  auto cloud = unit->download(*id);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->size(), direct_scan(*id).size());
  EXPECT_GT(flaky.dropped, 0);
  EXPECT_EQ(unit->modbus_reconnects(), flaky.dropped) << "one reconnect per dropped request";
  EXPECT_EQ(counting.connects, 1) << "the data stream went through the injected connector once";
}

TEST_F(TlsUnitTest, IdentifyProgramScanAndDownloadTheSameRayCastScan) {
  auto id = unit_->identify();
  ASSERT_TRUE(id.ok()) << id.error().message;
  EXPECT_EQ(id->vendor, "tlsbim");
  EXPECT_EQ(id->model, "SimTLS-360");
  EXPECT_EQ(id->serial, "SIM-0001");
  EXPECT_EQ(id->firmware_major, 1);
  EXPECT_EQ(id->firmware_minor, 2);

  ASSERT_TRUE(unit_->set_program(kProgram).ok());
  auto program = unit_->program();
  ASSERT_TRUE(program.ok());
  EXPECT_DOUBLE_EQ(program->horizontal_step_deg, 2.0);
  EXPECT_DOUBLE_EQ(program->vertical_fov_min_deg, -60.0);
  EXPECT_DOUBLE_EQ(program->max_range_m, 30.0);

  auto scan_id = unit_->start_scan();
  ASSERT_TRUE(scan_id.ok()) << scan_id.error().message;
  EXPECT_EQ(*scan_id, 1);
  auto done = unit_->wait_until_scanned(20s);
  ASSERT_TRUE(done.ok()) << done.error().message;
  EXPECT_EQ(done->state, TlsState::transferring);
  EXPECT_DOUBLE_EQ(done->progress_pct, 100.0);
  EXPECT_EQ(done->points_per_block, 256);
  EXPECT_EQ(done->data_port, simulator_->data_port());

  auto cloud = unit_->download(*scan_id);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  const PointCloud expected = direct_scan(*scan_id);
  EXPECT_GT(expected.size(), 10000u);  // 180 x 76 rays, nearly all return in a closed box
  EXPECT_EQ(done->point_count, expected.size());
  EXPECT_EQ(done->block_count, (expected.size() + 255) / 256);
  expect_same_points(*cloud, expected);
  EXPECT_EQ(unit_->stream_resumes(), 0);
  EXPECT_TRUE(wait_for_state(TlsState::idle, 5s));

  // The finished scan stays downloadable until the next start.
  auto again = unit_->download(*scan_id);
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->size(), expected.size());
  auto unknown = unit_->download(*scan_id + 1);
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().code, DeviceErrc::not_available);
}

TEST_F(TlsUnitTest, CutDataStreamRightAfterStartResumesWithNoPointLostOrDuplicated) {
  sim::TlsFaults faults;
  faults.cut_stream_after_blocks = 5;  // each cut lands in the middle of a frame
  faults.cut_stream_times = 3;
  simulator_->set_faults(faults);
  const std::uint16_t id = scan();
  auto cloud = unit_->download(id);  // right away: the stream waits for the scan
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(unit_->stream_resumes(), 3);
  expect_same_points(*cloud, direct_scan(id));
}

// Reads one frame from a raw data connection; a data block's points are appended to `cloud`.
Result<FrameHeader> read_frame(const TcpSocket& socket, PointCloud& cloud) {
  std::vector<std::uint8_t> header(kFrameHeaderSize), body;
  if (auto r = socket.read_exact(header, 5s); !r) return r.error();
  auto h = decode_frame_header(header);
  if (!h) return h.error();
  body.resize(h->body_size());
  if (auto r = socket.read_exact(body, 5s); !r) return r.error();
  if (auto r = decode_frame_body(*h, header, body, cloud); !r) return r.error();
  return h;
}

Result<TcpSocket> request_scan(std::uint16_t port, std::uint32_t scan_id, std::uint32_t first_block) {
  auto socket = TcpSocket::connect("127.0.0.1", port, 1s);
  if (!socket) return socket;
  if (auto w = socket->write_all(encode_request({scan_id, first_block}), 1s); !w) return w.error();
  return socket;
}

TEST_F(TlsUnitTest, FirstBlockArrivesWhileTheScanIsStillRunning) {
  sim::TlsFaults hold;
  hold.hold_scan_after_rows = 1;  // the first rows handed out: the scan cannot end before the test lifts it
  simulator_->set_faults(hold);
  const std::uint16_t id = scan();
  auto stream = request_scan(simulator_->data_port(), id, 0);
  ASSERT_TRUE(stream.ok()) << stream.error().message;
  PointCloud received;
  auto first = read_frame(*stream, received);
  ASSERT_TRUE(first.ok()) << first.error().message;
  EXPECT_EQ(first->block, 0u);
  EXPECT_EQ(first->flags, 0u);
  EXPECT_EQ(first->point_count, 256u);

  // The block came while the unit is scanning; the registers count the points so far.
  auto during = unit_->status();
  ASSERT_TRUE(during.ok()) << during.error().message;
  EXPECT_EQ(during->state, TlsState::scanning);
  EXPECT_LT(during->progress_pct, 100.0);
  const PointCloud expected = direct_scan(id);
  // However many rows the workers had finished when the hold began (scheduling decides), the
  // count is that of whole rows handed out, a prefix of the scan.
  EXPECT_GE(during->point_count, 256u);
  EXPECT_LE(during->point_count, expected.size());
  EXPECT_EQ(during->block_count, during->point_count / 256);
  // A resume past anything that exists waits for the scan's end to know it is past the end.
  auto past = request_scan(simulator_->data_port(), id, 1'000'000);
  ASSERT_TRUE(past.ok()) << past.error().message;

  simulator_->set_faults({});  // the head turns on
  std::uint32_t next = 1;
  for (;;) {
    auto h = read_frame(*stream, received);
    ASSERT_TRUE(h.ok()) << h.error().message;
    ASSERT_EQ(h->block, next);
    ASSERT_EQ(h->flags & kFlagError, 0u);
    if ((h->flags & kFlagEnd) != 0) break;
    ++next;
  }
  expect_same_points(received, expected);
  auto after = unit_->status();
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->point_count, expected.size());
  EXPECT_EQ(after->block_count, next);
  EXPECT_EQ(after->block_count, (expected.size() + 255) / 256);
  EXPECT_DOUBLE_EQ(after->progress_pct, 100.0);

  PointCloud none;
  auto refused = read_frame(*past, none);
  ASSERT_TRUE(refused.ok()) << refused.error().message;
  EXPECT_EQ(refused->flags, kFlagError);
  EXPECT_EQ(refused->block, static_cast<std::uint32_t>(StreamRefusal::past_end));

  // The streamed scan equals a download of the completed one.
  auto again = unit_->download(id);
  ASSERT_TRUE(again.ok()) << again.error().message;
  expect_same_points(*again, received);
}

TEST_F(TlsUnitTest, DownloadStartedRightAfterStartReceivesBlocksWhileScanning) {
  sim::TlsFaults hold;
  hold.hold_scan_after_rows = 1;
  simulator_->set_faults(hold);
  auto watcher = observer();
  ASSERT_NE(watcher, nullptr);
  const std::uint64_t sent_before = simulator_->blocks_sent();
  const std::uint16_t id = scan();
  auto pending = std::async(std::launch::async, [&] { return unit_->download(id); });
  const TlsStatus held = wait_until_held_blocks_sent(*watcher, sent_before);
  // Every block cast so far went out to the downloading driver, and the scan is not done.
  EXPECT_EQ(held.state, TlsState::scanning);
  EXPECT_LT(held.progress_pct, 100.0);
  EXPECT_GT(held.block_count, 0u);
  simulator_->set_faults({});
  auto cloud = pending.get();
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(unit_->stream_resumes(), 0);  // no frame waited for longer than stream_timeout
  const PointCloud expected = direct_scan(id);
  expect_same_points(*cloud, expected);

  auto after = unit_->download(id);
  ASSERT_TRUE(after.ok()) << after.error().message;
  expect_same_points(*after, *cloud);
  EXPECT_TRUE(wait_for_state(TlsState::idle, 5s));
}

TEST_F(TlsUnitTest, CutDataStreamWhileScanningResumesWithNoPointLostOrDuplicated) {
  sim::TlsFaults faults;
  faults.hold_scan_after_rows = 1;
  faults.cut_stream_after_blocks = 1;  // connections 1-3 send 1 block and half of the next
  faults.cut_stream_times = 3;
  simulator_->set_faults(faults);
  auto watcher = observer();
  ASSERT_NE(watcher, nullptr);
  const std::uint64_t sent_before = simulator_->blocks_sent();
  const std::uint16_t id = scan();
  auto pending = std::async(std::launch::async, [&] { return unit_->download(id); });
  // Blocks 0-2 come over the three cut connections, 3 on only over the fourth: once every
  // existing block is out, all three cuts and resumes happened while the scan was held.
  const TlsStatus held = wait_until_held_blocks_sent(*watcher, sent_before);
  EXPECT_EQ(held.state, TlsState::scanning);
  EXPECT_GE(held.block_count, 4u);
  simulator_->set_faults({});
  auto cloud = pending.get();
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(unit_->stream_resumes(), 3);
  const PointCloud expected = direct_scan(id);
  expect_same_points(*cloud, expected);
}

TEST_F(TlsUnitTest, AbortWhileStreamingEndsTheStreamWithARefusal) {
  sim::TlsFaults hold;
  hold.hold_scan_after_rows = 1;
  simulator_->set_faults(hold);
  const std::uint16_t id = scan();
  auto stream = request_scan(simulator_->data_port(), id, 0);
  ASSERT_TRUE(stream.ok()) << stream.error().message;
  PointCloud received;
  auto first = read_frame(*stream, received);
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_TRUE(unit_->abort().ok());
  // The blocks already cast may still come; then the refusal, and nothing else.
  for (std::uint32_t next = 1;; ++next) {
    auto h = read_frame(*stream, received);
    ASSERT_TRUE(h.ok()) << h.error().message;
    if ((h->flags & kFlagError) != 0) {
      EXPECT_EQ(h->block, static_cast<std::uint32_t>(StreamRefusal::aborted));
      break;
    }
    ASSERT_EQ(h->block, next);
    ASSERT_EQ(h->flags, 0u);
  }
  auto s = unit_->status();
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->state, TlsState::idle);
  EXPECT_EQ(s->error_code, TlsErrorCode::aborted);
  // The held scan gave up with the abort; the next one runs through and matches.
  simulator_->set_faults({});
  const std::uint16_t next = scan();
  auto cloud = unit_->download(next);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  expect_same_points(*cloud, direct_scan(next));
}

TEST_F(TlsUnitTest, StopWhileAScanIsHeldAndStreamingIsPrompt) {
  sim::TlsFaults hold;
  hold.hold_scan_after_rows = 1;
  simulator_->set_faults(hold);
  const std::uint16_t id = scan();
  auto stream = request_scan(simulator_->data_port(), id, 0);
  ASSERT_TRUE(stream.ok()) << stream.error().message;
  PointCloud received;
  ASSERT_TRUE(read_frame(*stream, received).ok());
  const auto t0 = std::chrono::steady_clock::now();
  simulator_->stop();  // wakes the held scan and the data thread waiting for the next block
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  // The connection is closed, not answered with more frames than had been cast.
  for (;;) {
    auto h = read_frame(*stream, received);
    if (!h.ok()) break;
    ASSERT_EQ(h->flags, 0u);
  }
  EXPECT_LT(received.size(), direct_scan(id).size());
}

TEST_F(TlsUnitTest, ModbusExceptionsAreNamedErrors) {
  sim::TlsFaults faults;
  faults.exception_input_register = reg::kState;
  faults.exception_code = 0x04;
  simulator_->set_faults(faults);
  auto s = unit_->status();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, DeviceErrc::device_fault);
  EXPECT_NE(s.error().message.find("Modbus exception 0x04 (server device failure)"), std::string::npos) << s.error().message;
  EXPECT_TRUE(unit_->identify().ok());  // registers outside the fault still answer

  faults = {};
  faults.exception_holding_register = reg::kMaxRange;
  faults.exception_code = 0x03;
  simulator_->set_faults(faults);
  const Status st = unit_->set_program(kProgram);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().code, DeviceErrc::protocol);
  EXPECT_NE(st.error().message.find("illegal data value"), std::string::npos) << st.error().message;
  EXPECT_EQ(unit_->modbus_reconnects(), 0);  // an exception is an answer, not a lost link
}

TEST_F(TlsUnitTest, LostModbusConnectionIsReestablished) {
  sim::TlsFaults faults;
  faults.drop_modbus_at_request = 1;
  simulator_->set_faults(faults);
  auto id = unit_->identify();
  ASSERT_TRUE(id.ok()) << id.error().message;
  EXPECT_EQ(id->vendor, "tlsbim");
  EXPECT_EQ(unit_->modbus_reconnects(), 1);
  EXPECT_TRUE(unit_->status().ok());

  // A unit that is gone for good: bounded reconnects, then a disconnect error.
  simulator_->stop();
  const auto t0 = std::chrono::steady_clock::now();
  auto s = unit_->status();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, DeviceErrc::disconnected) << s.error().message;
  EXPECT_NE(s.error().message.find("after 4 reconnects"), std::string::npos) << s.error().message;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
}

TEST_F(TlsUnitTest, GarbageOnTheDataStreamIsAnErrorValue) {
  // Garbage after two good blocks on every connection: each resume makes progress, so the
  // download still completes, exactly.
  sim::TlsFaults faults;
  faults.garbage_after_blocks = 2;
  faults.garbage_times = 1000;
  simulator_->set_faults(faults);
  const std::uint16_t id = scan();
  auto resumed = unit_->download(id);
  ASSERT_TRUE(resumed.ok()) << resumed.error().message;
  EXPECT_GT(unit_->stream_resumes(), 10);
  const PointCloud expected = direct_scan(id);
  expect_same_points(*resumed, expected);

  // Garbage before any good block, every time: bounded retries, then an error value.
  faults.garbage_after_blocks = 0;
  simulator_->set_faults(faults);
  auto cloud = unit_->download(id);
  ASSERT_FALSE(cloud.ok());
  EXPECT_EQ(cloud.error().code, DeviceErrc::bad_frame);
  EXPECT_NE(cloud.error().message.find("TLSB"), std::string::npos) << cloud.error().message;

  // Garbage sent to the unit's data port is refused; the unit keeps serving.
  auto raw = TcpSocket::connect("127.0.0.1", simulator_->data_port(), 1s);
  ASSERT_TRUE(raw.ok());
  const std::vector<std::uint8_t> junk(kRequestSize, 0xEE);
  ASSERT_TRUE(raw->write_all(junk, 1s).ok());
  std::vector<std::uint8_t> header(kFrameHeaderSize);
  ASSERT_TRUE(raw->read_exact(header, 2s).ok());
  auto h = decode_frame_header(header);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h->flags, kFlagError);
  EXPECT_EQ(h->block, static_cast<std::uint32_t>(StreamRefusal::bad_request));

  simulator_->set_faults({});
  auto good = unit_->download(id);
  ASSERT_TRUE(good.ok()) << good.error().message;
  expect_same_points(*good, expected);
}

TEST_F(TlsUnitTest, AbortEndsTheScan) {
  const std::uint16_t id = scan();
  ASSERT_TRUE(unit_->abort().ok());
  auto s = unit_->status();
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->state, TlsState::idle);
  EXPECT_EQ(s->error_code, TlsErrorCode::aborted);
  auto cloud = unit_->download(id);
  ASSERT_FALSE(cloud.ok());
  EXPECT_EQ(cloud.error().code, DeviceErrc::device_fault);
  EXPECT_NE(cloud.error().message.find("aborted"), std::string::npos);
  // A new scan after the abort runs normally.
  const std::uint16_t next = scan();
  EXPECT_EQ(next, id + 1);
  EXPECT_TRUE(unit_->wait_until_scanned(20s).ok());
}

// The dual-axis compensator (input registers 110-114): nothing before the first scan; then the
// head's tilt as the scan started, read by the driver; out of range beyond its 5 deg.
TEST_F(TlsUnitTest, CompensatorReadsTheHeadsTiltOfEachScan) {
  auto before = unit_->compensator();
  ASSERT_TRUE(before.ok()) << before.error().message;
  EXPECT_EQ(before->state, CompensatorState::none);
  for (const double tilt_deg : {2.0, 7.0}) {
    sim::TlsUnitSimulatorConfig config;
    config.scanner = scene_.scanner;
    config.scanner.tilt_deg = tilt_deg;
    config.scanner.tilt_azimuth_deg = 30.0;
    config.seed = kSeed;
    auto tilted = sim::TlsUnitSimulator::start(mesh_, world_, config);
    ASSERT_TRUE(tilted.ok()) << tilted.error().message;
    auto unit = TlsUnit::connect("127.0.0.1", (*tilted)->modbus_port());
    ASSERT_TRUE(unit.ok()) << unit.error().message;
    ASSERT_TRUE((*unit)->set_program(kProgram).ok());
    ASSERT_TRUE((*unit)->start_scan().ok());
    auto reading = (*unit)->compensator();
    ASSERT_TRUE(reading.ok()) << reading.error().message;
    if (tilt_deg > config.scanner.inclinometer_range_deg) {
      EXPECT_EQ(reading->state, CompensatorState::out_of_range) << tilt_deg;
      continue;
    }
    ASSERT_EQ(reading->state, CompensatorState::valid);
    const Eigen::Matrix3d R_world_scanner = (world_.T_world_base() * sim::T_base_scanner_true(config.scanner)).linear();
    const Inclination truth = inclination_of(R_world_scanner);
    // The compensator's sigma is 0.003 deg; 1 urad is the register's resolution.
    EXPECT_NEAR(rad_to_deg(reading->x_rad), rad_to_deg(truth.x_rad), 0.015);
    EXPECT_NEAR(rad_to_deg(reading->y_rad), rad_to_deg(truth.y_rad), 0.015);
    EXPECT_NEAR(rad_to_deg(tilt_angle({reading->x_rad, reading->y_rad})), tilt_deg, 0.02);
  }
}

}  // namespace
}  // namespace tlsbim::dev::tls
