// The TLS data stream codec and the Modbus register map, byte for byte.
#include <gtest/gtest.h>

#include <string_view>
#include <vector>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/tls/register_map.hpp"
#include "tlsbim/devices/tls/stream_codec.hpp"

namespace tlsbim::dev::tls {
namespace {

using Bytes = std::vector<std::uint8_t>;

std::span<const std::uint8_t> as_bytes(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

PointCloud one_point() {
  PointCloud c;
  c.push_back({1.0f, -2.0f, 0.5f}, 0.25f);
  return c;
}

TEST(TlsStreamCodec, Crc32OfTheCheckVector) {
  EXPECT_EQ(crc32(as_bytes("123456789")), 0xCBF43926u);
  EXPECT_EQ(crc32(as_bytes("")), 0u);
  // A running CRC over two pieces equals the CRC of the whole (tail shorter than a word).
  EXPECT_EQ(crc32(as_bytes("6789"), crc32(as_bytes("12345"))), 0xCBF43926u);
  EXPECT_EQ(crc32(as_bytes("9"), crc32(as_bytes("12345678"))), 0xCBF43926u);
}

TEST(TlsStreamCodec, RequestBytes) {
  const Bytes expected = {'T', 'L', 'S', 'R', 0x2A, 0x00, 0x00, 0x00, 0x04, 0x03, 0x02, 0x01};
  EXPECT_EQ(encode_request({42, 0x01020304}), expected);
  auto r = decode_request(expected);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->scan_id, 42u);
  EXPECT_EQ(r->first_block, 0x01020304u);
  Bytes wrong = expected;
  wrong[3] = 'X';
  EXPECT_EQ(decode_request(wrong).error().code, DeviceErrc::bad_frame);
  EXPECT_FALSE(decode_request(std::span(expected).first(11)).ok());
}

TEST(TlsStreamCodec, FrameBytes) {
  Bytes out;
  encode_frame(3, 0, one_point(), 0, 1, out);
  const Bytes expected = {'T', 'L', 'S', 'B', 3, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0,   // header
                          0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xC0,             // x = 1, y = -2
                          0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x80, 0x3E,             // z = 0.5, i = 0.25
                          0x0F, 0x38, 0xE3, 0x9E};                                    // CRC32 0x9EE3380F
  EXPECT_EQ(out, expected);
}

TEST(TlsStreamCodec, EndFrameBytes) {
  Bytes out;
  encode_empty_frame(7, kFlagEnd, out);
  const Bytes expected = {'T', 'L', 'S', 'B', 7, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0x63, 0x59, 0x42, 0x35};
  EXPECT_EQ(out, expected);
}

TEST(TlsStreamCodec, FrameRoundTripAppendsThePoints) {
  PointCloud source;
  for (int i = 0; i < 10; ++i) source.push_back({0.1f * float(i), -1.5f, 3.0f + float(i)}, 0.05f * float(i));
  Bytes frame;
  encode_frame(9, 0, source, 4, 5, frame);
  ASSERT_EQ(frame.size(), kFrameHeaderSize + 5 * kPointSize + kCrcSize);
  auto h = decode_frame_header(std::span(frame).first(kFrameHeaderSize));
  ASSERT_TRUE(h.ok()) << h.error().message;
  EXPECT_EQ(h->block, 9u);
  EXPECT_EQ(h->point_count, 5u);
  EXPECT_EQ(h->body_size(), 5 * kPointSize + kCrcSize);
  PointCloud decoded;
  decoded.push_back({7.f, 7.f, 7.f}, 1.f);
  ASSERT_TRUE(decode_frame_body(*h, std::span(frame).first(16), std::span(frame).subspan(16), decoded).ok());
  ASSERT_EQ(decoded.size(), 6u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(decoded.points[i + 1], source.points[i + 4]);
    EXPECT_EQ(decoded.intensity[i + 1], source.intensity[i + 4]);
  }
}

TEST(TlsStreamCodec, CorruptFramesAreRejectedAndLeaveTheCloudAlone) {
  Bytes frame;
  encode_frame(0, 0, one_point(), 0, 1, frame);
  PointCloud cloud;
  for (std::size_t at : {std::size_t{5}, std::size_t{20}, frame.size() - 1}) {
    Bytes bad = frame;
    bad[at] ^= 0x01;
    auto h = decode_frame_header(std::span(bad).first(16));
    ASSERT_TRUE(h.ok());
    const Status st = decode_frame_body(*h, std::span(bad).first(16), std::span(bad).subspan(16), cloud);
    EXPECT_EQ(st.error().code, DeviceErrc::bad_frame);
    EXPECT_NE(st.error().message.find("CRC32"), std::string::npos);
  }
  EXPECT_TRUE(cloud.empty());
  Bytes garbage(16, 0xA5);
  EXPECT_EQ(decode_frame_header(garbage).error().code, DeviceErrc::bad_frame);
  Bytes huge = {'T', 'L', 'S', 'B', 0, 0, 0, 0, 0x01, 0x00, 0x01, 0x00, 0, 0, 0, 0};  // 65537 points
  EXPECT_FALSE(decode_frame_header(huge).ok());
  Bytes end_with_points = {'T', 'L', 'S', 'B', 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  EXPECT_FALSE(decode_frame_header(end_with_points).ok());
}

TEST(TlsRegisterMap, ProgramRegisters) {
  TlsProgram p{0.2, 0.25, -60.0, 90.0, 40.0};
  const reg::ProgramRegisters r = reg::encode_program(p);
  // 200, 250, -60000 = 0xFFFF15A0, 90000 = 0x00015F90, 4000.
  const reg::ProgramRegisters expected = {200, 250, 0xFFFF, 0x15A0, 0x0001, 0x5F90, 4000};
  EXPECT_EQ(r, expected);
  const TlsProgram back = reg::decode_program(r);
  EXPECT_DOUBLE_EQ(back.horizontal_step_deg, 0.2);
  EXPECT_DOUBLE_EQ(back.vertical_step_deg, 0.25);
  EXPECT_DOUBLE_EQ(back.vertical_fov_min_deg, -60.0);
  EXPECT_DOUBLE_EQ(back.vertical_fov_max_deg, 90.0);
  EXPECT_DOUBLE_EQ(back.max_range_m, 40.0);
  EXPECT_TRUE(reg::validate_program(p).ok());
  EXPECT_FALSE(reg::validate_program({0.0, 0.2, -60, 90, 40}).ok());
  EXPECT_FALSE(reg::validate_program({0.2, 0.2, 10, -10, 40}).ok());
  EXPECT_FALSE(reg::validate_program({0.2, 0.2, -95, 90, 40}).ok());
  EXPECT_FALSE(reg::validate_program({0.2, 0.2, -60, 90, 700}).ok());
}

TEST(TlsRegisterMap, IdentityAndStatusRegisters) {
  const TlsIdentity id{"Acme", "TLS-9", "0123456789ABCDEFXYZ", 3, 1, 4, 1};
  const reg::IdentityRegisters r = reg::encode_identity(id);
  EXPECT_EQ(r[0], 0x4163);  // "Ac"
  EXPECT_EQ(r[1], 0x6D65);  // "me"
  EXPECT_EQ(r[2], 0x0000);
  EXPECT_EQ(r[reg::kFirmware], 3);
  const TlsIdentity back = reg::decode_identity(r);
  EXPECT_EQ(back.vendor, "Acme");
  EXPECT_EQ(back.model, "TLS-9");
  EXPECT_EQ(back.serial, "0123456789ABCDEF");  // cut to 16 characters
  EXPECT_EQ(back.firmware_patch, 4);

  TlsStatus s;
  s.state = TlsState::transferring;
  s.progress_pct = 12.34;
  s.point_count = 0x00012345;
  s.block_count = 3;
  s.scan_id = 7;
  s.data_port = 5020;
  s.points_per_block = 4096;
  const reg::StatusRegisters sr = reg::encode_status(s);
  const reg::StatusRegisters expected = {2, 1234, 0, 0x0001, 0x2345, 0, 3, 7, 5020, 4096};
  EXPECT_EQ(sr, expected);
  const TlsStatus sb = reg::decode_status(sr);
  EXPECT_EQ(sb.state, TlsState::transferring);
  EXPECT_EQ(sb.point_count, 0x00012345u);
  EXPECT_DOUBLE_EQ(sb.progress_pct, 12.34);
}

TEST(TlsRegisterMap, CompensatorRegisters) {
  // 1 deg = 17453 urad = 0x0000442D; -0.001 rad = -1000 urad = 0xFFFFFC18 (two's complement, high word first).
  const TlsCompensator c{CompensatorState::valid, 0.0174533, -0.001};
  const reg::CompensatorRegisters r = reg::encode_compensator(c);
  const reg::CompensatorRegisters expected = {1, 0x0000, 0x442D, 0xFFFF, 0xFC18};
  EXPECT_EQ(r, expected);
  const TlsCompensator back = reg::decode_compensator(r);
  EXPECT_EQ(back.state, CompensatorState::valid);
  EXPECT_DOUBLE_EQ(back.x_rad, 17453e-6);
  EXPECT_DOUBLE_EQ(back.y_rad, -1000e-6);
  EXPECT_EQ(reg::decode_compensator({2, 0, 0, 0, 0}).state, CompensatorState::out_of_range);
  EXPECT_EQ(reg::decode_compensator({0, 0, 0, 0, 0}).state, CompensatorState::none);
  EXPECT_EQ(reg::kCompensator + reg::kCompensatorCount, reg::kInputRegisterCount);
}

}  // namespace
}  // namespace tlsbim::dev::tls
