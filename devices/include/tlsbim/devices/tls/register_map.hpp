// The TLS unit's Modbus register map (docs/devices/tls-modbus.md) and its pure encoding:
// addresses, scaling and word order shared by the driver and the simulator.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/devices/tls/tls_types.hpp"

namespace tlsbim::dev::tls::reg {

// Input registers (function 04, read-only).
inline constexpr int kVendor = 0;            // 8 registers, 16 ASCII characters
inline constexpr int kModel = 8;             // 8 registers
inline constexpr int kSerial = 16;           // 8 registers
inline constexpr int kFirmware = 24;         // major, minor, patch
inline constexpr int kProtocolVersion = 27;
inline constexpr int kIdentityCount = 28;    // registers 0..27
inline constexpr int kStringRegisters = 8;
inline constexpr int kState = 100;           // TlsState
inline constexpr int kProgress = 101;        // 0.01 %
inline constexpr int kErrorCode = 102;       // TlsErrorCode
inline constexpr int kPointCount = 103;      // uint32, high word first (103, 104)
inline constexpr int kBlockCount = 105;      // uint32, high word first (105, 106)
inline constexpr int kScanId = 107;
inline constexpr int kDataPort = 108;
inline constexpr int kPointsPerBlock = 109;
inline constexpr int kStatusCount = 10;      // registers 100..109
inline constexpr int kCompensator = 110;     // CompensatorState
inline constexpr int kInclinationX = 111;    // int32 two's complement, high word first, microradians (111, 112)
inline constexpr int kInclinationY = 113;    // int32, microradians (113, 114)
inline constexpr int kCompensatorCount = 5;  // registers 110..114
inline constexpr int kInputRegisterCount = 115;

// Holding registers (function 03 read, 06/16 write).
inline constexpr int kHorizontalStep = 0;    // uint16, 0.001 deg
inline constexpr int kVerticalStep = 1;      // uint16, 0.001 deg
inline constexpr int kFovMin = 2;            // int32 two's complement, high word first, 0.001 deg
inline constexpr int kFovMax = 4;            // int32, high word first, 0.001 deg
inline constexpr int kMaxRange = 6;          // uint16, 0.01 m
inline constexpr int kProgramCount = 7;

// Coils (function 01 read, 05 write; write 1 to trigger, they read back 0).
inline constexpr int kStartCoil = 0;
inline constexpr int kAbortCoil = 1;
inline constexpr int kCoilCount = 2;

using ProgramRegisters = std::array<std::uint16_t, kProgramCount>;
using StatusRegisters = std::array<std::uint16_t, kStatusCount>;
using IdentityRegisters = std::array<std::uint16_t, kIdentityCount>;
using CompensatorRegisters = std::array<std::uint16_t, kCompensatorCount>;

// Checks a program against the map's ranges (steps 0.001..65.535 deg, FOV within
// [-90, 90] with min < max, range 0.01..655.35 m); invalid_argument names the field.
Status validate_program(const TlsProgram& program);
ProgramRegisters encode_program(const TlsProgram& program);  // rounds to the register units
TlsProgram decode_program(const ProgramRegisters& registers);

IdentityRegisters encode_identity(const TlsIdentity& identity);  // strings cut to 16 chars
TlsIdentity decode_identity(const IdentityRegisters& registers);

StatusRegisters encode_status(const TlsStatus& status);
TlsStatus decode_status(const StatusRegisters& registers);

// Angles round to whole microradians and clamp to the int32 range; an unknown state decodes as none.
CompensatorRegisters encode_compensator(const TlsCompensator& compensator);
TlsCompensator decode_compensator(const CompensatorRegisters& registers);

// Two registers, high word first.
void put_u32(std::span<std::uint16_t, 2> out, std::uint32_t value) noexcept;
std::uint32_t get_u32(std::span<const std::uint16_t, 2> in) noexcept;

}  // namespace tlsbim::dev::tls::reg
