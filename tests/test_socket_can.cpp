#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

#include "tlsbim/devices/can/socket_can_channel.hpp"

using namespace tlsbim::dev;

namespace {
bool kernel_has_pf_can() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}
}  // namespace

TEST(SocketCan, MissingAddressFamilyOrInterfaceIsAClearError) {
  SocketCanConfig config;
  config.interface = "tlsbimcan9";  // never exists
  config.filters.push_back({0x200, 0x700});
  auto channel = SocketCanChannel::open(config);
  ASSERT_FALSE(channel.ok());
  EXPECT_EQ(channel.error().code, DeviceErrc::not_available);
  EXPECT_EQ(std::string(channel.error().code.category().name()), "tlsbim.device");
  if (!kernel_has_pf_can()) {
    EXPECT_NE(channel.error().message.find("address family PF_CAN not available on this system"), std::string::npos)
        << channel.error().message;
    EXPECT_NE(channel.error().message.find("can kernel module"), std::string::npos);
  } else {
    EXPECT_NE(channel.error().message.find("no such interface"), std::string::npos) << channel.error().message;
  }
  EXPECT_NE(channel.error().message.find("tlsbimcan9"), std::string::npos);
}

TEST(SocketCan, InterfaceNameTooLong) {
  SocketCanConfig config;
  config.interface = "an-interface-name-longer-than-ifnamsiz";
  auto channel = SocketCanChannel::open(config);
  ASSERT_FALSE(channel.ok());
  EXPECT_EQ(channel.error().code, DeviceErrc::not_available);
}

TEST(SocketCan, DescribesErrorFrameClasses) {
  can_frame f{};
  f.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL;
  f.len = CAN_ERR_DLC;
  EXPECT_EQ(describe_can_error_frame(f), "controller problem, bus-off");
  f.can_id = CAN_ERR_FLAG;
  EXPECT_EQ(describe_can_error_frame(f), "unspecified error class");
}

// An interface that goes down or away is a lost link the driver reconnects after, not an
// OS failure.
TEST(SocketCan, InterfaceDownOrGoneIsADisconnect) {
  EXPECT_EQ(socket_can_errno_code(ENETDOWN), DeviceErrc::disconnected);
  EXPECT_EQ(socket_can_errno_code(ENODEV), DeviceErrc::disconnected);
  EXPECT_EQ(socket_can_errno_code(ENXIO), DeviceErrc::disconnected);
  EXPECT_EQ(socket_can_errno_code(EPERM), DeviceErrc::io);
  EXPECT_EQ(socket_can_errno_code(ENOBUFS), DeviceErrc::io);
}
