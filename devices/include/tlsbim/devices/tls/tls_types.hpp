// What a TLS unit is, what it is told to scan and what it reports: the values the Modbus
// register map (docs/devices/tls-modbus.md) carries, in engineering units.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace tlsbim::dev::tls {

struct TlsIdentity {
  std::string vendor, model, serial;  // at most 16 ASCII characters each
  std::uint16_t firmware_major = 0, firmware_minor = 0, firmware_patch = 0;
  std::uint16_t protocol_version = 1;
};

// One scan program: a full 360 deg turn in horizontal steps, the vertical field of view
// swept in vertical steps at each of them (both ends included).
struct TlsProgram {
  double horizontal_step_deg = 0.2;
  double vertical_step_deg = 0.2;
  double vertical_fov_min_deg = -60.0;
  double vertical_fov_max_deg = 90.0;
  double max_range_m = 40.0;
};

enum class TlsState : std::uint16_t { idle = 0, scanning = 1, transferring = 2, error = 3 };

// The error code register: why the last scan failed or stopped.
enum class TlsErrorCode : std::uint16_t { none = 0, invalid_program = 1, aborted = 2, simulation_failed = 3 };

struct TlsStatus {
  TlsState state = TlsState::idle;
  double progress_pct = 0.0;  // ray casting of the current scan, 0..100
  TlsErrorCode error_code = TlsErrorCode::none;
  std::uint32_t point_count = 0;  // points cast so far while scanning; the total once complete
  std::uint32_t block_count = 0;  // whole blocks so far while scanning; the total once complete
  std::uint16_t scan_id = 0;      // 0 before the first scan
  std::uint16_t data_port = 0;    // TCP port of the data stream
  std::uint16_t points_per_block = 0;
};

// The dual-axis compensator's reading, taken when a scan starts and held until the next one:
// the head's tilt about its own x and y axes (common/inclination.hpp's convention).
enum class CompensatorState : std::uint16_t { none = 0, valid = 1, out_of_range = 2 };
struct TlsCompensator {
  CompensatorState state = CompensatorState::none;  // none: the unit has no compensator, or no scan yet
  double x_rad = 0.0, y_rad = 0.0;                  // meaningful when valid
};

std::string_view state_name(TlsState state) noexcept;
std::string_view error_code_name(TlsErrorCode code) noexcept;

}  // namespace tlsbim::dev::tls
