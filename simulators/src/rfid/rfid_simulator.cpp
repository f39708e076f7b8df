#include "tlsbim/simulators/rfid/rfid_simulator.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "tlsbim/simulators/rfid/iso_host_responder.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::sim {

namespace rfid = dev::rfid;
using Clock = std::chrono::steady_clock;

namespace {

Error os_error(const std::string& what) { return dev::device_error(dev::DeviceErrc::io, "RFID simulator: " + what + ": " + std::strerror(errno)); }

rfid::Bytes hex_to_bytes(std::string hex) {
  if (hex.size() % 2 != 0) hex.insert(hex.begin(), '0');
  rfid::Bytes out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) out.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  return out;
}

rfid::Transponder to_transponder(const TagObservation& o) {
  rfid::Transponder t;
  t.tr_type = rfid::kTrTypeEpcGen2;
  t.iddt = 0x00;
  t.id = hex_to_bytes(o.tag);
  const double magnitude = std::clamp(std::round(-o.rssi_dbm), 0.0, 255.0);
  t.antennas.push_back({static_cast<std::uint8_t>(o.antenna), static_cast<std::uint8_t>(magnitude)});
  return t;
}

// Writes everything to a non-blocking fd, waiting at most `budget` for room.
void write_fully(int fd, const rfid::Bytes& bytes, std::chrono::milliseconds budget) {
  const auto until = Clock::now() + budget;
  std::size_t done = 0;
  while (done < bytes.size() && Clock::now() < until) {
    // A client that went away gives EPIPE, not SIGPIPE (which would kill the simulator's host).
    ssize_t n = ::send(fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == ENOTSOCK) n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{fd, POLLOUT, 0};
      ::poll(&p, 1, 20);
    } else {
      return;
    }
  }
}

struct Link {
  int fd = -1;
  bool pty = false;
  rfid::Bytes in;
  Clock::time_point last_rx{};
  std::unique_ptr<IsoHostResponder> responder;  // its own paging state (0x94 more data)
};

}  // namespace

struct RfidSimulator::Impl {
  Impl(const Scene& scene, const WorldState& w, RfidSimulatorConfig c) : world(w), config(std::move(c)), field(scene, config.field) {
    seed = config.field.seed != 0 ? config.field.seed : scene.seed;
    faults = config.faults;
  }
  ~Impl() {
    halt();
    for (int fd : {master, slave_keep, listener, wake[0], wake[1]}) {
      if (fd >= 0) ::close(fd);
    }
    for (auto& l : clients) ::close(l.fd);
  }

  Status open_pty();
  Status open_tcp();
  void run();
  void halt() {
    if (!thread.joinable()) return;
    const char b = 1;
    [[maybe_unused]] const auto n = ::write(wake[1], &b, 1);
    thread.join();
  }
  void on_readable(Link& link);
  void serve(Link& link);
  std::unique_ptr<IsoHostResponder> responder();
  void send(Link& link, const rfid::Bytes& frame);

  const WorldState& world;
  RfidSimulatorConfig config;
  RfidField field;
  std::uint64_t seed = 1;
  std::mutex faults_mutex;
  RfidFaults faults;
  std::atomic<std::uint64_t> answers{0}, rounds{0};

  int master = -1, slave_keep = -1, listener = -1;
  int wake[2] = {-1, -1};
  std::string pty_path;
  std::uint16_t port = 0;
  Link pty_link;
  std::vector<Link> clients;
  std::thread thread;
};

Status RfidSimulator::Impl::open_pty() {
  master = ::posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0) return os_error("posix_openpt");
  if (::grantpt(master) != 0 || ::unlockpt(master) != 0) return os_error("grantpt/unlockpt");
  char name[128];
  if (::ptsname_r(master, name, sizeof name) != 0) return os_error("ptsname_r");
  pty_path = name;
  // Holding the slave open keeps the master from seeing a hang-up whenever a driver closes it.
  slave_keep = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (slave_keep < 0) return os_error("open " + pty_path);
  termios tio{};
  if (::tcgetattr(slave_keep, &tio) != 0) return os_error("tcgetattr " + pty_path);
  ::cfmakeraw(&tio);
  if (::tcsetattr(slave_keep, TCSANOW, &tio) != 0) return os_error("tcsetattr " + pty_path);
  ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
  ::fcntl(master, F_SETFD, FD_CLOEXEC);
  pty_link.fd = master;
  pty_link.pty = true;
  pty_link.responder = responder();
  return {};
}

Status RfidSimulator::Impl::open_tcp() {
  listener = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listener < 0) return os_error("socket");
  const int one = 1;
  ::setsockopt(listener, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(config.tcp_port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(listener, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return os_error("bind 127.0.0.1:" + std::to_string(config.tcp_port));
  if (::listen(listener, 4) != 0) return os_error("listen");
  socklen_t len = sizeof addr;
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &len);
  port = ntohs(addr.sin_port);
  return {};
}

void RfidSimulator::Impl::run() {
  for (;;) {
    std::vector<pollfd> fds{{wake[0], POLLIN, 0}};
    if (master >= 0) fds.push_back({master, POLLIN, 0});
    if (listener >= 0) fds.push_back({listener, POLLIN, 0});
    for (const auto& c : clients) fds.push_back({c.fd, POLLIN, 0});
    if (::poll(fds.data(), fds.size(), 50) < 0 && errno != EINTR) return;
    if (fds[0].revents != 0) return;
    std::size_t k = 1;
    if (master >= 0 && (fds[k++].revents & POLLIN)) on_readable(pty_link);
    if (listener >= 0 && (fds[k++].revents & POLLIN)) {
      const int fd = ::accept4(listener, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd >= 0) clients.push_back(Link{fd, false, {}, Clock::now(), responder()});
    }
    for (std::size_t i = 0; i < clients.size() && k < fds.size(); ++i, ++k) {
      if (fds[k].revents != 0) on_readable(clients[i]);
    }
    std::erase_if(clients, [](const Link& l) { return l.fd < 0; });
    // A request cut off half-way is dropped once the line has been quiet for a while.
    const auto drop_stale = [](Link& l) {
      if (!l.in.empty() && Clock::now() - l.last_rx > std::chrono::milliseconds(200)) l.in.clear();
    };
    drop_stale(pty_link);
    for (auto& c : clients) drop_stale(c);
  }
}

void RfidSimulator::Impl::on_readable(Link& link) {
  std::uint8_t chunk[1024];
  for (;;) {
    const ssize_t n = ::read(link.fd, chunk, sizeof chunk);
    if (n > 0) {
      link.in.insert(link.in.end(), chunk, chunk + n);
      link.last_rx = Clock::now();
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EAGAIN) break;
    if (!link.pty) {  // the client closed its connection
      ::close(link.fd);
      link.fd = -1;
    }
    return;
  }
  serve(link);
}

void RfidSimulator::Impl::serve(Link& link) {
  for (const rfid::Bytes& answer : link.responder->serve(link.in)) {
    if (link.fd < 0) return;  // a fault closed the link
    send(link, answer);
  }
}

std::unique_ptr<IsoHostResponder> RfidSimulator::Impl::responder() {
  return std::make_unique<IsoHostResponder>(config.address, config.info, config.page_size, [this] {
    std::vector<rfid::Transponder> tags;
    for (const auto& o : field.read(world.T_world_base(), rounds++)) tags.push_back(to_transponder(o));
    return tags;
  });
}

void RfidSimulator::Impl::send(Link& link, const rfid::Bytes& frame) {
  bool corrupt = false, truncate = false, garbage = false, disconnect = false;
  {
    std::lock_guard lock(faults_mutex);
    if (faults.silent) return;
  }
  const std::uint64_t index = answers.fetch_add(1);
  Rng rng(derive_seed(seed, 0xFA17, index));
  {
    std::lock_guard lock(faults_mutex);
    const bool counted = faults.clean_first <= 0;
    if (!counted) --faults.clean_first;
    const auto pick = [&](int& next, double probability) {
      const double u = rng.uniform();
      if (counted && next > 0) {
        --next;
        return true;
      }
      return u < probability;
    };
    garbage = pick(faults.garbage_next, faults.garbage);
    corrupt = pick(faults.corrupt_next, faults.corrupt_crc);
    truncate = pick(faults.truncate_next, faults.truncate);
    disconnect = !link.pty && pick(faults.disconnect_next, 0.0);
  }
  if (disconnect) {
    ::close(link.fd);
    link.fd = -1;
    link.in.clear();
    return;
  }
  rfid::Bytes out = frame;
  if (garbage) {
    out.resize(1 + rng.next() % 24);
    for (auto& b : out) b = static_cast<std::uint8_t>(rng.next());
  } else if (corrupt) {
    out.back() = static_cast<std::uint8_t>(out.back() ^ (1 + rng.next() % 255));
  } else if (truncate) {
    out.resize(1 + rng.next() % (out.size() - 1));
  }
  write_fully(link.fd, out, std::chrono::milliseconds(500));
}

RfidSimulator::RfidSimulator(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RfidSimulator::~RfidSimulator() { stop(); }

Result<std::unique_ptr<RfidSimulator>> RfidSimulator::start(const Scene& scene, const WorldState& world, RfidSimulatorConfig config) {
  auto impl = std::make_unique<Impl>(scene, world, std::move(config));
  if (::pipe2(impl->wake, O_CLOEXEC | O_NONBLOCK) != 0) return os_error("pipe2");
  if (impl->config.serve_pty) {
    if (auto st = impl->open_pty(); !st) return st.error();
  }
  if (impl->config.serve_tcp) {
    if (auto st = impl->open_tcp(); !st) return st.error();
  }
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] { raw->run(); });
  return std::unique_ptr<RfidSimulator>(new RfidSimulator(std::move(impl)));
}

void RfidSimulator::stop() { impl_->halt(); }
const std::string& RfidSimulator::pty_path() const { return impl_->pty_path; }
std::uint16_t RfidSimulator::tcp_port() const { return impl_->port; }
void RfidSimulator::set_faults(const RfidFaults& faults) {
  std::lock_guard lock(impl_->faults_mutex);
  impl_->faults = faults;
}
std::uint64_t RfidSimulator::answers_sent() const { return impl_->answers.load(); }
std::uint64_t RfidSimulator::inventories() const { return impl_->rounds.load(); }

}  // namespace tlsbim::sim
