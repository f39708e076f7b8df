#include <gtest/gtest.h>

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
