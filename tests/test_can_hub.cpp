#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "can_test_util.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/devices/can/virtual_can_channel.hpp"
#include "tlsbim/devices/can/virtual_can_hub.hpp"

using namespace std::chrono_literals;
using namespace tlsbim;
using namespace tlsbim::dev;

namespace {

struct Bus {
  std::unique_ptr<VirtualCanHub> hub;
  std::vector<std::unique_ptr<VirtualCanChannel>> nodes;
};

Bus make_bus(std::size_t n, CanFaults faults = {}) {
  Bus bus;
  VirtualCanHubConfig config;
  config.path = test::unique_socket_path("hub");
  config.faults = faults;
  auto hub = VirtualCanHub::start(config);
  EXPECT_TRUE(hub.ok()) << (hub ? "" : hub.error().message);
  bus.hub = std::move(hub.value());
  for (std::size_t i = 0; i < n; ++i) {
    auto node = VirtualCanChannel::connect(config.path);
    EXPECT_TRUE(node.ok()) << (node ? "" : node.error().message);
    bus.nodes.push_back(std::move(node.value()));
  }
  EXPECT_TRUE(bus.hub->wait_for_nodes(n, 2s));
  return bus;
}

can_frame frame_with(canid_t id, std::uint32_t payload) {
  unsigned char data[8] = {};
  std::memcpy(data, &payload, sizeof(payload));
  data[7] = static_cast<unsigned char>(id & 0xFF);
  return make_can_frame(id, data, 8);
}

bool same(const can_frame& a, const can_frame& b) {
  return a.can_id == b.can_id && a.len == b.len && std::memcmp(a.data, b.data, 8) == 0;
}

}  // namespace

TEST(VirtualCanHub, FramesReachEveryOtherNodeButNotTheSender) {
  Bus bus = make_bus(3);
  const can_frame f = frame_with(0x123, 0xDEADBEEF);
  ASSERT_TRUE(bus.nodes[0]->send(f, 100ms).ok());
  for (int i : {1, 2}) {
    auto got = bus.nodes[static_cast<std::size_t>(i)]->receive(1s);
    ASSERT_TRUE(got.ok()) << got.error().message;
    EXPECT_TRUE(same(*got, f));
  }
  auto echo = bus.nodes[0]->receive(50ms);
  ASSERT_FALSE(echo.ok());
  EXPECT_EQ(echo.error().code, DeviceErrc::timeout);
  EXPECT_NE(echo.error().message.find(bus.hub->path()), std::string::npos);
}

TEST(VirtualCanHub, KeepsDatagramBoundariesAndOrder) {
  Bus bus = make_bus(2);
  std::vector<can_frame> sent;
  for (std::uint32_t i = 0; i < 100; ++i) {
    sent.push_back(frame_with(0x100 + (i % 0x80), i * 2654435761u));
    ASSERT_TRUE(bus.nodes[0]->send(sent.back(), 100ms).ok());
  }
  const unsigned char junk[5] = {1, 2, 3, 4, 5};
  ASSERT_TRUE(bus.nodes[0]->send_raw(junk, sizeof(junk), 100ms).ok());
  const can_frame last = frame_with(0x7FF, 42);
  ASSERT_TRUE(bus.nodes[0]->send(last, 100ms).ok());
  for (const auto& f : sent) {
    auto got = bus.nodes[1]->receive(1s);
    ASSERT_TRUE(got.ok()) << got.error().message;
    EXPECT_TRUE(same(*got, f));
  }
  auto bad = bus.nodes[1]->receive(1s);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, DeviceErrc::bad_frame);
  EXPECT_NE(bad.error().message.find("5 bytes"), std::string::npos) << bad.error().message;
  auto after = bus.nodes[1]->receive(1s);
  ASSERT_TRUE(after.ok());
  EXPECT_TRUE(same(*after, last));
}

TEST(VirtualCanHub, DropInjectionIsSeededAndDeterministic) {
  CanFaults faults;
  faults.drop_probability = 0.3;
  faults.seed = 77;
  Bus bus = make_bus(2, faults);
  constexpr std::uint32_t kFrames = 300;
  std::vector<std::uint32_t> got;
  std::thread reader([&] {
    for (;;) {  // until the bus stays quiet: the last frames may all have been dropped
      auto f = bus.nodes[1]->receive(500ms);
      if (!f) return;
      std::uint32_t v = 0;
      std::memcpy(&v, f->data, sizeof(v));
      got.push_back(v);
    }
  });
  for (std::uint32_t i = 0; i < kFrames; ++i) ASSERT_TRUE(bus.nodes[0]->send(frame_with(0x10, i), 200ms).ok());
  reader.join();
  // The hub draws one uniform per frame from Rng(seed): the survivors are predictable.
  Rng rng(faults.seed);
  std::vector<std::uint32_t> expected;
  for (std::uint32_t i = 0; i < kFrames; ++i) {
    if (!(rng.uniform() < faults.drop_probability)) expected.push_back(i);
  }
  EXPECT_EQ(got, expected);
  const auto stats = bus.hub->stats();
  EXPECT_EQ(stats.received, kFrames);
  EXPECT_EQ(stats.dropped + stats.delivered, kFrames);
  EXPECT_EQ(stats.overflow, 0u);
  EXPECT_GT(stats.dropped, 50u);
}

TEST(VirtualCanHub, DelayInjectionHoldsFramesAndKeepsOrder) {
  CanFaults faults;
  faults.delay = 40ms;
  Bus bus = make_bus(2, faults);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint32_t i = 0; i < 10; ++i) ASSERT_TRUE(bus.nodes[0]->send(frame_with(0x20, i), 100ms).ok());
  for (std::uint32_t i = 0; i < 10; ++i) {
    auto f = bus.nodes[1]->receive(2s);
    ASSERT_TRUE(f.ok()) << f.error().message;
    if (i == 0) {
      EXPECT_GE(std::chrono::steady_clock::now() - t0, 40ms);
    }
    std::uint32_t v = 0;
    std::memcpy(&v, f->data, sizeof(v));
    EXPECT_EQ(v, i);
  }
  bus.hub->set_faults({});  // back to an ideal bus
  ASSERT_TRUE(bus.nodes[0]->send(frame_with(0x21, 1), 100ms).ok());
  EXPECT_TRUE(bus.nodes[1]->receive(1s).ok());
}

TEST(VirtualCanHub, NodesLeaveAndHubStopsCleanly) {
  Bus bus = make_bus(3);
  bus.nodes.pop_back();
  EXPECT_TRUE(bus.hub->wait_for_nodes(2, 1s));
  const unsigned char nothing = 0;
  ASSERT_TRUE(bus.nodes[0]->send_raw(&nothing, 0, 100ms).ok());  // an empty datagram is no hang-up
  ASSERT_TRUE(bus.nodes[0]->send(frame_with(0x30, 3), 100ms).ok());
  auto f = bus.nodes[1]->receive(1s);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(bus.hub->node_count(), 2u);
  const std::string path = bus.hub->path();
  bus.hub.reset();  // joins its thread, closes every node
  auto gone = bus.nodes[1]->receive(1s);
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.error().code, DeviceErrc::disconnected);
  EXPECT_NE(::access(path.c_str(), F_OK), 0);  // socket file removed
}

TEST(VirtualCanHub, ConnectWithoutHubAndSecondHubOnALivePath) {
  const std::string path = test::unique_socket_path("none");
  auto node = VirtualCanChannel::connect(path);
  ASSERT_FALSE(node.ok());
  EXPECT_EQ(node.error().code, DeviceErrc::not_available);
  EXPECT_NE(node.error().message.find(path), std::string::npos);

  Bus bus = make_bus(1);
  VirtualCanHubConfig again;
  again.path = bus.hub->path();
  auto second = VirtualCanHub::start(again);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.error().code, DeviceErrc::busy);
}

TEST(VirtualCanChannel, ReconnectsToAHubRestartedAtTheSamePath) {
  Bus bus = make_bus(2);
  const std::string path = bus.hub->path();
  bus.hub.reset();
  auto gone = bus.nodes[0]->receive(1s);
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.error().code, DeviceErrc::disconnected);
  // No hub yet: reconnect says so, naming the path, and the channel stays as it was.
  const Status early = bus.nodes[0]->reconnect();
  ASSERT_FALSE(early.ok());
  EXPECT_EQ(early.error().code, DeviceErrc::not_available);
  EXPECT_NE(early.error().message.find(path), std::string::npos) << early.error().message;
  const Status still = bus.nodes[0]->send(frame_with(0x40, 0), 100ms);
  ASSERT_FALSE(still.ok());
  EXPECT_EQ(still.error().code, DeviceErrc::disconnected);

  VirtualCanHubConfig config;
  config.path = path;
  auto hub = VirtualCanHub::start(config);  // the old hub removed its socket file
  ASSERT_TRUE(hub.ok()) << hub.error().message;
  bus.hub = std::move(hub.value());
  for (auto& node : bus.nodes) {
    const Status s = node->reconnect();
    ASSERT_TRUE(s.ok()) << s.error().message;
  }
  ASSERT_TRUE(bus.hub->wait_for_nodes(2, 2s));
  EXPECT_EQ(bus.nodes[0]->name(), "vcan:" + path);
  const can_frame a = frame_with(0x41, 1), b = frame_with(0x42, 2);
  ASSERT_TRUE(bus.nodes[0]->send(a, 100ms).ok());
  auto got_a = bus.nodes[1]->receive(1s);
  ASSERT_TRUE(got_a.ok()) << got_a.error().message;
  EXPECT_TRUE(same(*got_a, a));
  ASSERT_TRUE(bus.nodes[1]->send(b, 100ms).ok());
  auto got_b = bus.nodes[0]->receive(1s);
  ASSERT_TRUE(got_b.ok()) << got_b.error().message;
  EXPECT_TRUE(same(*got_b, b));
}

// reconnect() on a working channel, while another thread receives on it: the receiver never
// sees an error (the socket is swapped under the same descriptor), and frames flow on the new
// connection; the hub drops the old one.
TEST(VirtualCanChannel, ReconnectBesideAReceivingThread) {
  Bus bus = make_bus(2);
  const can_frame a = frame_with(0x51, 1), b = frame_with(0x52, 2);
  std::atomic<bool> got_b{false};
  std::string receive_error;
  std::thread receiver([&] {
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (std::chrono::steady_clock::now() < deadline) {
      auto f = bus.nodes[1]->receive(20ms);
      if (f && same(*f, b)) {
        got_b = true;
        return;
      }
      if (!f && f.error().code != DeviceErrc::timeout) {
        receive_error = f.error().message;
        return;
      }
    }
  });
  struct Join {  // an ASSERT below must not leave the thread running
    std::thread& t;
    ~Join() {
      if (t.joinable()) t.join();
    }
  } join{receiver};
  const Status s = bus.nodes[1]->reconnect();
  ASSERT_TRUE(s.ok()) << s.error().message;
  // Node 1 speaks first: once node 0 hears it, the hub has accepted node 1's new connection.
  ASSERT_TRUE(bus.nodes[1]->send(a, 100ms).ok());
  auto got_a = bus.nodes[0]->receive(1s);
  ASSERT_TRUE(got_a.ok()) << got_a.error().message;
  EXPECT_TRUE(same(*got_a, a));
  ASSERT_TRUE(bus.nodes[0]->send(b, 100ms).ok());
  receiver.join();
  EXPECT_TRUE(got_b.load()) << receive_error;
  EXPECT_TRUE(bus.hub->wait_for_nodes(2, 2s));  // the old connection is gone, not counted
}

TEST(VirtualCanHub, StartsOverAStaleSocketFile) {
  const std::string path = test::unique_socket_path("stale");
  {  // a hub that died without removing its socket file
    const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET, 0);
    ASSERT_GE(fd, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0);
    ::close(fd);
  }
  ASSERT_EQ(::access(path.c_str(), F_OK), 0);
  VirtualCanHubConfig config;
  config.path = path;
  auto hub = VirtualCanHub::start(config);
  ASSERT_TRUE(hub.ok()) << hub.error().message;
  auto node = VirtualCanChannel::connect(path);
  ASSERT_TRUE(node.ok()) << node.error().message;
  EXPECT_TRUE(hub.value()->wait_for_nodes(1, 2s));
}

namespace {
// A transport that does not override reconnect().
class FixedChannel final : public CanChannel {
 public:
  Status send(const can_frame&, std::chrono::milliseconds) override { return {}; }
  Result<can_frame> receive(std::chrono::milliseconds) override {
    return device_error(DeviceErrc::timeout, "fixed: no frame");
  }
  std::string name() const override { return "fixed0"; }
};
}  // namespace

TEST(CanChannel, DefaultReconnectSaysTheTransportCannot) {
  FixedChannel channel;
  const Status s = channel.reconnect();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, DeviceErrc::not_available);
  EXPECT_NE(s.error().message.find("fixed0"), std::string::npos) << s.error().message;
}
