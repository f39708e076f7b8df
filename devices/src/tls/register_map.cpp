#include "tlsbim/devices/tls/register_map.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>

namespace tlsbim::dev::tls {

std::string_view state_name(TlsState state) noexcept {
  switch (state) {
    case TlsState::idle: return "idle";
    case TlsState::scanning: return "scanning";
    case TlsState::transferring: return "transferring";
    case TlsState::error: return "error";
  }
  return "unknown state";
}

std::string_view error_code_name(TlsErrorCode code) noexcept {
  switch (code) {
    case TlsErrorCode::none: return "no error";
    case TlsErrorCode::invalid_program: return "invalid scan program";
    case TlsErrorCode::aborted: return "scan aborted";
    case TlsErrorCode::simulation_failed: return "scan failed";
  }
  return "unknown error code";
}

namespace reg {
namespace {

std::uint16_t to_u16(double value, double scale) {
  return static_cast<std::uint16_t>(std::lround(value * scale));
}
std::int32_t to_i32(double value, double scale) { return static_cast<std::int32_t>(std::lround(value * scale)); }

void put_string(std::span<std::uint16_t> out, const std::string& text) {
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto hi = 2 * i < text.size() ? static_cast<std::uint8_t>(text[2 * i]) : std::uint8_t{0};
    const auto lo = 2 * i + 1 < text.size() ? static_cast<std::uint8_t>(text[2 * i + 1]) : std::uint8_t{0};
    out[i] = static_cast<std::uint16_t>((hi << 8) | lo);
  }
}

std::string get_string(std::span<const std::uint16_t> in) {
  std::string text;
  for (const std::uint16_t word : in) {
    for (const auto c : {static_cast<char>(word >> 8), static_cast<char>(word & 0xFF)}) {
      if (c == '\0') return text;
      text.push_back(c);
    }
  }
  return text;
}

Error bad_program(const std::string& what) {
  return make_error(Errc::invalid_argument, "TLS scan program: " + what);
}

}  // namespace

void put_u32(std::span<std::uint16_t, 2> out, std::uint32_t value) noexcept {
  out[0] = static_cast<std::uint16_t>(value >> 16);
  out[1] = static_cast<std::uint16_t>(value & 0xFFFF);
}

std::uint32_t get_u32(std::span<const std::uint16_t, 2> in) noexcept {
  return (static_cast<std::uint32_t>(in[0]) << 16) | in[1];
}

Status validate_program(const TlsProgram& p) {
  const auto step_ok = [](double deg) { return std::isfinite(deg) && deg >= 0.0005 && deg <= 65.535; };
  if (!step_ok(p.horizontal_step_deg)) return bad_program("horizontal step must be in [0.001, 65.535] deg");
  if (!step_ok(p.vertical_step_deg)) return bad_program("vertical step must be in [0.001, 65.535] deg");
  if (!(p.vertical_fov_min_deg >= -90.0 && p.vertical_fov_max_deg <= 90.0))
    return bad_program("vertical field of view must lie within [-90, 90] deg");
  if (!(p.vertical_fov_min_deg < p.vertical_fov_max_deg))
    return bad_program("vertical field of view minimum must be below its maximum");
  if (!(p.max_range_m >= 0.005 && p.max_range_m <= 655.35)) return bad_program("max range must be in [0.01, 655.35] m");
  return {};
}

ProgramRegisters encode_program(const TlsProgram& p) {
  ProgramRegisters r{};
  r[kHorizontalStep] = to_u16(p.horizontal_step_deg, 1000.0);
  r[kVerticalStep] = to_u16(p.vertical_step_deg, 1000.0);
  put_u32(std::span<std::uint16_t, 2>(&r[kFovMin], 2), static_cast<std::uint32_t>(to_i32(p.vertical_fov_min_deg, 1000.0)));
  put_u32(std::span<std::uint16_t, 2>(&r[kFovMax], 2), static_cast<std::uint32_t>(to_i32(p.vertical_fov_max_deg, 1000.0)));
  r[kMaxRange] = to_u16(p.max_range_m, 100.0);
  return r;
}

TlsProgram decode_program(const ProgramRegisters& r) {
  TlsProgram p;
  p.horizontal_step_deg = r[kHorizontalStep] / 1000.0;
  p.vertical_step_deg = r[kVerticalStep] / 1000.0;
  p.vertical_fov_min_deg = static_cast<std::int32_t>(get_u32(std::span<const std::uint16_t, 2>(&r[kFovMin], 2))) / 1000.0;
  p.vertical_fov_max_deg = static_cast<std::int32_t>(get_u32(std::span<const std::uint16_t, 2>(&r[kFovMax], 2))) / 1000.0;
  p.max_range_m = r[kMaxRange] / 100.0;
  return p;
}

IdentityRegisters encode_identity(const TlsIdentity& id) {
  IdentityRegisters r{};
  put_string(std::span(r).subspan(kVendor, kStringRegisters), id.vendor);
  put_string(std::span(r).subspan(kModel, kStringRegisters), id.model);
  put_string(std::span(r).subspan(kSerial, kStringRegisters), id.serial);
  r[kFirmware] = id.firmware_major;
  r[kFirmware + 1] = id.firmware_minor;
  r[kFirmware + 2] = id.firmware_patch;
  r[kProtocolVersion] = id.protocol_version;
  return r;
}

TlsIdentity decode_identity(const IdentityRegisters& r) {
  TlsIdentity id;
  id.vendor = get_string(std::span(r).subspan(kVendor, kStringRegisters));
  id.model = get_string(std::span(r).subspan(kModel, kStringRegisters));
  id.serial = get_string(std::span(r).subspan(kSerial, kStringRegisters));
  id.firmware_major = r[kFirmware];
  id.firmware_minor = r[kFirmware + 1];
  id.firmware_patch = r[kFirmware + 2];
  id.protocol_version = r[kProtocolVersion];
  return id;
}

StatusRegisters encode_status(const TlsStatus& s) {
  StatusRegisters r{};
  auto at = [&](int address) -> std::uint16_t& { return r[static_cast<std::size_t>(address - kState)]; };
  at(kState) = static_cast<std::uint16_t>(s.state);
  at(kProgress) = to_u16(s.progress_pct, 100.0);
  at(kErrorCode) = static_cast<std::uint16_t>(s.error_code);
  put_u32(std::span<std::uint16_t, 2>(&at(kPointCount), 2), s.point_count);
  put_u32(std::span<std::uint16_t, 2>(&at(kBlockCount), 2), s.block_count);
  at(kScanId) = s.scan_id;
  at(kDataPort) = s.data_port;
  at(kPointsPerBlock) = s.points_per_block;
  return r;
}

TlsStatus decode_status(const StatusRegisters& r) {
  auto at = [&](int address) -> const std::uint16_t& { return r[static_cast<std::size_t>(address - kState)]; };
  TlsStatus s;
  s.state = static_cast<TlsState>(at(kState));
  s.progress_pct = at(kProgress) / 100.0;
  s.error_code = static_cast<TlsErrorCode>(at(kErrorCode));
  s.point_count = get_u32(std::span<const std::uint16_t, 2>(&at(kPointCount), 2));
  s.block_count = get_u32(std::span<const std::uint16_t, 2>(&at(kBlockCount), 2));
  s.scan_id = at(kScanId);
  s.data_port = at(kDataPort);
  s.points_per_block = at(kPointsPerBlock);
  return s;
}

CompensatorRegisters encode_compensator(const TlsCompensator& c) {
  CompensatorRegisters r{};
  r[0] = static_cast<std::uint16_t>(c.state);
  const auto micro = [](double rad) {
    const double v = std::clamp(std::round(rad * 1e6), -2147483648.0, 2147483647.0);
    return static_cast<std::uint32_t>(static_cast<std::int32_t>(v));
  };
  put_u32(std::span<std::uint16_t, 2>(&r[static_cast<std::size_t>(kInclinationX - kCompensator)], 2), micro(c.x_rad));
  put_u32(std::span<std::uint16_t, 2>(&r[static_cast<std::size_t>(kInclinationY - kCompensator)], 2), micro(c.y_rad));
  return r;
}

TlsCompensator decode_compensator(const CompensatorRegisters& r) {
  TlsCompensator c;
  c.state = r[0] == 1 ? CompensatorState::valid : (r[0] == 2 ? CompensatorState::out_of_range : CompensatorState::none);
  const auto rad = [&](int address) {
    const std::uint32_t raw = get_u32(std::span<const std::uint16_t, 2>(&r[static_cast<std::size_t>(address - kCompensator)], 2));
    return static_cast<double>(static_cast<std::int32_t>(raw)) * 1e-6;
  };
  c.x_rad = rad(kInclinationX);
  c.y_rad = rad(kInclinationY);
  return c;
}

}  // namespace reg
}  // namespace tlsbim::dev::tls
