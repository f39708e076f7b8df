#include "tlsbim/devices/rfid/serial_transport.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>

#include "fd_io.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev::rfid {
namespace {

bool baud_constant(int baud, speed_t& out) {
  switch (baud) {
    case 9600: out = B9600; return true;
    case 19200: out = B19200; return true;
    case 38400: out = B38400; return true;
    case 57600: out = B57600; return true;
    case 115200: out = B115200; return true;
    case 230400: out = B230400; return true;
    default: return false;
  }
}

Status configure(int fd, const SerialConfig& c) {
  speed_t speed{};
  if (!baud_constant(c.baud, speed)) {
    return make_error(Errc::invalid_argument, "serial port " + c.path + ": unsupported baud rate " + std::to_string(c.baud));
  }
  if ((c.parity != 'N' && c.parity != 'E' && c.parity != 'O') || (c.data_bits != 7 && c.data_bits != 8) || (c.stop_bits != 1 && c.stop_bits != 2)) {
    return make_error(Errc::invalid_argument, "serial port " + c.path + ": framing must be 7/8 data bits, parity N/E/O, 1/2 stop bits");
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    return device_error(DeviceErrc::io, "serial port " + c.path + " is not a terminal: " + detail::errno_text(errno));
  }
  ::cfmakeraw(&tio);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | PARODD | CSTOPB | CRTSCTS);
  tio.c_cflag |= static_cast<tcflag_t>((c.data_bits == 8 ? CS8 : CS7) | CLOCAL | CREAD);
  if (c.parity != 'N') tio.c_cflag |= PARENB;
  if (c.parity == 'O') tio.c_cflag |= PARODD;
  if (c.stop_bits == 2) tio.c_cflag |= CSTOPB;
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    // Linux answers EINVAL when none of the changes can be made. A pseudo-terminal has no
    // parity, so re-configuring one that is already set up (a reconnect) fails that way
    // although the line is as asked: accept it when all but the parity bits match.
    termios now{};
    const tcflag_t parity = PARENB | PARODD;
    if (errno == EINVAL && ::tcgetattr(fd, &now) == 0 && (now.c_cflag & ~parity) == (tio.c_cflag & ~parity) &&
        ::cfgetospeed(&now) == speed && now.c_lflag == tio.c_lflag && now.c_iflag == tio.c_iflag) {
      return {};
    }
    return device_error(DeviceErrc::io, "serial port " + c.path + ": cannot set " + std::to_string(c.baud) + " baud: " + detail::errno_text(errno));
  }
  return {};
}

}  // namespace

Result<std::unique_ptr<SerialTransport>> SerialTransport::open(const SerialConfig& config) {
  const int fd = ::open(config.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    const auto code = (err == ENOENT || err == ENXIO || err == ENODEV) ? DeviceErrc::not_available : DeviceErrc::io;
    return device_error(code, "serial port " + config.path + " cannot be opened: " + detail::errno_text(err) +
                                  (err == EACCES ? " (is the user in the dialout group?)" : ""));
  }
  if (auto st = configure(fd, config); !st) {
    ::close(fd);
    return st.error();
  }
  ::tcflush(fd, TCIOFLUSH);
  return std::unique_ptr<SerialTransport>(new SerialTransport(config, fd));
}

SerialTransport::~SerialTransport() {
  if (fd_ >= 0) ::close(fd_);
}

Result<Bytes> SerialTransport::transact(std::span<const std::uint8_t> request, std::chrono::milliseconds timeout) {
  const auto deadline = detail::Clock::now() + timeout;
  ::tcflush(fd_, TCIFLUSH);  // stale bytes from an earlier, broken answer
  if (auto st = detail::drain_input(fd_, detail::ZeroRead::empty, config_.path); !st) return st.error();
  if (auto st = detail::write_all(fd_, request, deadline, config_.path); !st) return st.error();
  return detail::read_frame(fd_, deadline, config_.inter_byte_timeout, detail::ZeroRead::empty, config_.path);
}

}  // namespace tlsbim::dev::rfid
