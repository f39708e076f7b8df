#include <gtest/gtest.h>

#include "tlsbim/common/backoff.hpp"
#include "tlsbim/common/error.hpp"
#include "tlsbim/common/hex.hpp"

namespace tlsbim {
namespace {

Result<int> half(int x) {
  if (x % 2 != 0) return make_error(Errc::invalid_argument, "half: " + std::to_string(x) + " is odd");
  return x / 2;
}

TEST(Result, CarriesValueOrError) {
  const auto ok = half(4);
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok.value(), 2);
  const auto bad = half(3);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, Errc::invalid_argument);
  EXPECT_EQ(bad.error().message, "half: 3 is odd");
  EXPECT_STREQ(bad.error().code.category().name(), "tlsbim");
  EXPECT_EQ(bad.error().code.message(), "invalid argument");
}

TEST(Status, DefaultIsSuccess) {
  const Status s;
  EXPECT_TRUE(s.ok());
  const Status f = make_error(Errc::io_error, "disk full");
  EXPECT_FALSE(f.ok());
  EXPECT_EQ(f.error().code, make_error_code(Errc::io_error));
}

}  // namespace
// The one back-off rule (drivers, simulators and the session all use it).
TEST(Backoff, DoublesFromInitialUpToMax) {
  using std::chrono::milliseconds;
  constexpr Backoff b{milliseconds(20), milliseconds(150)};
  EXPECT_EQ(b.delay(1), milliseconds(20));
  EXPECT_EQ(b.delay(2), milliseconds(40));
  EXPECT_EQ(b.delay(3), milliseconds(80));
  EXPECT_EQ(b.delay(4), milliseconds(150));
  EXPECT_EQ(b.delay(100), milliseconds(150));
  EXPECT_EQ(b.delay(0), milliseconds(20));
  EXPECT_EQ((Backoff{milliseconds(0), milliseconds(0)}.delay(5)), milliseconds(1));  // never a busy loop
  EXPECT_EQ((Backoff{milliseconds(300), milliseconds(100)}.delay(2)), milliseconds(300));  // max below initial: initial
}

TEST(Hex, NumbersPaddedAndByteStrings) {
  EXPECT_EQ(hex(0x0200, 4), "0x0200");
  EXPECT_EQ(hex(0x7, 2), "0x07");
  EXPECT_EQ(hex(0x1ABC, 3), "0x1ABC");  // wider than asked: all of it, like printf's %03X
  EXPECT_EQ(hex(0xFFFFFFFFu, 8), "0xFFFFFFFF");
  const std::uint8_t epc[] = {0xE2, 0x80, 0x11, 0x0A};
  EXPECT_EQ(hex_bytes(epc), "E280110A");
  EXPECT_EQ(hex_bytes({}), "");
}

}  // namespace tlsbim
