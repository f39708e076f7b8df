// Frame-level I/O on a file descriptor (serial line or TCP socket) with deadlines: shared by
// SerialTransport and TcpTransport. Private to devices/src/rfid.
#pragma once

#include <chrono>
#include <span>
#include <string>

#include "tlsbim/common/error.hpp"
#include "tlsbim/devices/rfid/iso_host.hpp"

namespace tlsbim::dev::rfid::detail {

using Clock = std::chrono::steady_clock;

// How a read of 0 bytes is taken: the peer closed a socket; a raw tty (VMIN=0) merely has
// nothing, and reports a hang-up through poll.
enum class ZeroRead { closed, empty };

// Writes every byte before the deadline (the fd is non-blocking).
Status write_all(int fd, std::span<const std::uint8_t> bytes, Clock::time_point deadline, const std::string& endpoint);

// Reads one frame: the first byte before `deadline`, each further byte within `gap` of the
// previous one, until the declared size is reached or the bytes stop.
Result<Bytes> read_frame(int fd, Clock::time_point deadline, std::chrono::milliseconds gap, ZeroRead zero, const std::string& endpoint);

// Reads and drops whatever is waiting. An error only when the peer has closed the link.
Status drain_input(int fd, ZeroRead zero, const std::string& endpoint);

// "errno text (EIO)".
std::string errno_text(int err);

}  // namespace tlsbim::dev::rfid::detail
