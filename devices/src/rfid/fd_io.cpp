#include "fd_io.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::rfid::detail {
namespace {

int poll_ms(Clock::time_point until) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
  return static_cast<int>(std::clamp<long long>(left, 0, 60'000));
}

// 1: ready, 0: timed out, -1: error (errno set). `revents` gets poll's answer.
int wait_fd(int fd, short events, Clock::time_point until, short* revents = nullptr) {
  for (;;) {
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, poll_ms(until));
    if (r < 0 && errno == EINTR) continue;
    if (revents != nullptr) *revents = p.revents;
    return r;
  }
}

Error closed(const std::string& endpoint) { return device_error(DeviceErrc::disconnected, "RFID reader at " + endpoint + " closed the link"); }

}  // namespace

std::string errno_text(int err) { return std::strerror(err); }

Status write_all(int fd, std::span<const std::uint8_t> bytes, Clock::time_point deadline, const std::string& endpoint) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    // A socket whose peer went away must give EPIPE, not SIGPIPE (which kills the process):
    // send() with MSG_NOSIGNAL; a tty or pty is not a socket and takes write().
    ssize_t n = ::send(fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == ENOTSOCK) n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const int r = wait_fd(fd, POLLOUT, deadline);
      if (r == 0) return device_error(DeviceErrc::timeout, "RFID reader at " + endpoint + ": could not send the request in time");
      if (r > 0) continue;
    }
    const int err = errno;
    const auto code = (err == EPIPE || err == ECONNRESET) ? DeviceErrc::disconnected : DeviceErrc::io;
    return device_error(code, "RFID reader at " + endpoint + ": write failed: " + errno_text(err));
  }
  return {};
}

Result<Bytes> read_frame(int fd, Clock::time_point deadline, std::chrono::milliseconds gap, ZeroRead zero, const std::string& endpoint) {
  Bytes buf;
  for (;;) {
    const auto declared = declared_frame_size(buf);
    if (declared && buf.size() >= *declared) return buf;  // complete, or a declared size too small to hold it
    const std::size_t want = declared ? *declared - buf.size() : (buf.empty() ? 1 : 3 - buf.size());
    const auto until = buf.empty() ? deadline : Clock::now() + gap;
    short revents = 0;
    const int r = wait_fd(fd, POLLIN, until, &revents);
    if (r == 0) {
      if (buf.empty()) {
        return device_error(DeviceErrc::timeout, "RFID reader at " + endpoint + " did not answer in time (is it powered and on this port?)");
      }
      return buf;  // the bytes stopped: a short frame, decode_frame names it
    }
    if (r < 0) return device_error(DeviceErrc::io, "RFID reader at " + endpoint + ": poll failed: " + errno_text(errno));
    std::uint8_t chunk[512];
    const ssize_t n = ::read(fd, chunk, std::min(want, sizeof chunk));
    if (n > 0) {
      buf.insert(buf.end(), chunk, chunk + n);
      continue;
    }
    if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
    if (n == 0) {
      if (zero == ZeroRead::closed || (revents & POLLHUP) != 0) return closed(endpoint);
      continue;
    }
    const int err = errno;
    const auto code = (err == ECONNRESET || err == EIO) ? DeviceErrc::disconnected : DeviceErrc::io;
    return device_error(code, "RFID reader at " + endpoint + ": read failed: " + errno_text(err));
  }
}

Status drain_input(int fd, ZeroRead zero, const std::string& endpoint) {
  std::uint8_t chunk[512];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n > 0) continue;
    if (n < 0 && errno == EINTR) continue;
    if (n == 0 && zero == ZeroRead::closed) return closed(endpoint);
    return {};  // EAGAIN (nothing waiting) or an error the next read reports
  }
}

}  // namespace tlsbim::dev::rfid::detail
