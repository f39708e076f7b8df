#include "tlsbim/devices/can/virtual_can_hub.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <queue>
#include <thread>
#include <vector>

#include "tlsbim/common/random.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::dev {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kMaxDatagram = 72;
constexpr int kDrainPerWake = 64;  // datagrams read from one node before serving the others

struct Node {
  int fd = -1;
  std::uint64_t id = 0;
  bool dead = false;
};

struct Delayed {
  Clock::time_point due;
  std::uint64_t sequence = 0;  // keeps equal-due frames in sending order
  std::uint64_t sender = 0;
  std::size_t size = 0;
  std::array<unsigned char, kMaxDatagram> bytes{};
  bool operator>(const Delayed& o) const { return due != o.due ? due > o.due : sequence > o.sequence; }
};

// recv() returns 0 both for an empty datagram and for a closed peer; POLLRDHUP tells them apart.
bool hung_up(int fd) {
  pollfd p{fd, static_cast<short>(POLLRDHUP), 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR)) != 0;
}

Error os_error(const std::string& path, const std::string& what, int err) {
  return device_error(DeviceErrc::io, "virtual CAN hub " + path + ": " + what + ": " + std::strerror(err));
}

}  // namespace

struct VirtualCanHub::Impl {
  VirtualCanHubConfig config;
  int listen_fd = -1;
  int wake_fd = -1;
  std::thread thread;
  std::atomic<bool> stopping{false};

  mutable std::mutex mutex;  // guards node_count, faults, rng
  mutable std::condition_variable nodes_changed;
  std::size_t nodes_accepted = 0;
  CanFaults faults;
  Rng rng{1};

  std::atomic<std::uint64_t> received{0}, delivered{0}, dropped{0}, overflow{0};

  // Hub thread only.
  std::vector<Node> nodes;
  std::uint64_t next_node_id = 1;
  std::uint64_t next_sequence = 0;
  std::priority_queue<Delayed, std::vector<Delayed>, std::greater<>> delayed;

  void run();
  void accept_nodes();
  void read_node(Node& node);
  void route(std::uint64_t sender, const unsigned char* bytes, std::size_t size);
  void fan_out(std::uint64_t sender, const unsigned char* bytes, std::size_t size);
  void flush_due();
  void publish_node_count();
};

void VirtualCanHub::Impl::publish_node_count() {
  std::size_t live = 0;
  for (const auto& n : nodes) live += n.dead ? 0 : 1;
  {
    std::lock_guard lock(mutex);
    nodes_accepted = live;
  }
  nodes_changed.notify_all();
}

void VirtualCanHub::Impl::accept_nodes() {
  for (;;) {
    const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: none left; other errors: try again on the next wake
    if (nodes.size() >= config.max_nodes) {
      ::close(fd);
      continue;
    }
    nodes.push_back({fd, next_node_id++, false});
    publish_node_count();
  }
}

void VirtualCanHub::Impl::read_node(Node& node) {
  std::array<unsigned char, kMaxDatagram> buffer{};
  const std::size_t limit = std::min(config.max_datagram, kMaxDatagram);
  for (int i = 0; i < kDrainPerWake; ++i) {
    const ssize_t n = ::recv(node.fd, buffer.data(), limit, MSG_DONTWAIT);
    if (n == 0 && !hung_up(node.fd)) continue;  // an empty datagram: nothing to carry
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      node.dead = true;
      return;
    }
    if (n < 0) return;
    received.fetch_add(1, std::memory_order_relaxed);
    route(node.id, buffer.data(), static_cast<std::size_t>(n));
  }
}

void VirtualCanHub::Impl::route(std::uint64_t sender, const unsigned char* bytes, std::size_t size) {
  std::chrono::microseconds extra{0};
  {
    std::lock_guard lock(mutex);
    if (faults.drop_probability > 0.0 && rng.uniform() < faults.drop_probability) {
      dropped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    extra = faults.delay;
    if (faults.delay_jitter.count() > 0) {
      extra += std::chrono::microseconds(
          static_cast<long long>(rng.uniform() * static_cast<double>(faults.delay_jitter.count())));
    }
  }
  if (extra.count() <= 0) {
    fan_out(sender, bytes, size);
    return;
  }
  if (delayed.size() >= config.max_delayed) {
    overflow.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  Delayed d;
  d.due = Clock::now() + extra;
  d.sequence = next_sequence++;
  d.sender = sender;
  d.size = size;
  std::memcpy(d.bytes.data(), bytes, size);
  delayed.push(d);
}

void VirtualCanHub::Impl::fan_out(std::uint64_t sender, const unsigned char* bytes, std::size_t size) {
  for (auto& node : nodes) {
    if (node.id == sender || node.dead) continue;
    const ssize_t n = ::send(node.fd, bytes, size, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n >= 0) {
      delivered.fetch_add(1, std::memory_order_relaxed);
    } else if (errno == EAGAIN) {
      overflow.fetch_add(1, std::memory_order_relaxed);  // a node that does not read loses frames
    } else {
      node.dead = true;
    }
  }
}

void VirtualCanHub::Impl::flush_due() {
  const auto now = Clock::now();
  while (!delayed.empty() && delayed.top().due <= now) {
    const Delayed d = delayed.top();
    delayed.pop();
    fan_out(d.sender, d.bytes.data(), d.size);
  }
}

void VirtualCanHub::Impl::run() {
  std::vector<pollfd> fds;
  while (!stopping.load()) {
    fds.clear();
    fds.push_back({wake_fd, POLLIN, 0});
    fds.push_back({listen_fd, POLLIN, 0});
    for (const auto& n : nodes) fds.push_back({n.fd, POLLIN, 0});
    timespec timeout{};
    timespec* timeout_ptr = nullptr;
    if (!delayed.empty()) {
      const auto left = std::max(Clock::duration::zero(), delayed.top().due - Clock::now());
      const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
      timeout.tv_sec = static_cast<time_t>(ns / 1000000000);
      timeout.tv_nsec = static_cast<long>(ns % 1000000000);
      timeout_ptr = &timeout;
    }
    const int rc = ::ppoll(fds.data(), static_cast<nfds_t>(fds.size()), timeout_ptr, nullptr);
    if (rc < 0 && errno != EINTR) break;
    if (stopping.load()) break;
    if (rc > 0) {
      if ((fds[0].revents & POLLIN) != 0) {
        eventfd_t value = 0;
        (void)::eventfd_read(wake_fd, &value);
      }
      for (std::size_t i = 0; i < nodes.size(); ++i) {
        const short revents = fds[i + 2].revents;
        if ((revents & POLLIN) != 0) {
          read_node(nodes[i]);
        } else if ((revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
          nodes[i].dead = true;
        }
      }
      if ((fds[1].revents & POLLIN) != 0) accept_nodes();
    }
    flush_due();
    bool removed = false;
    for (auto it = nodes.begin(); it != nodes.end();) {
      if (it->dead) {
        ::close(it->fd);
        it = nodes.erase(it);
        removed = true;
      } else {
        ++it;
      }
    }
    if (removed) publish_node_count();
  }
}

Result<std::unique_ptr<VirtualCanHub>> VirtualCanHub::start(const VirtualCanHubConfig& config) {
  sockaddr_un addr{};
  const std::string& path = config.path;
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return device_error(DeviceErrc::not_available, "virtual CAN hub: socket path '" + path +
                                                       "' is empty or longer than " +
                                                       std::to_string(sizeof(addr.sun_path) - 1) + " bytes");
  }
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);

  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->faults = config.faults;
  impl->rng = Rng(config.faults.seed);

  struct stat st{};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      return device_error(DeviceErrc::busy, "virtual CAN hub " + path + ": path exists and is not a socket");
    }
    const int probe = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    const bool live = probe >= 0 && ::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0;
    if (probe >= 0) ::close(probe);
    if (live) return device_error(DeviceErrc::busy, "virtual CAN hub " + path + ": another hub listens there");
    ::unlink(path.c_str());  // stale socket file from a hub that died
  }

  impl->listen_fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (impl->listen_fd < 0) return os_error(path, "socket", errno);
  if (::bind(impl->listen_fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) < 0) {
    const int err = errno;
    ::close(impl->listen_fd);
    return os_error(path, "bind", err);
  }
  if (::listen(impl->listen_fd, 64) < 0) {
    const int err = errno;
    ::close(impl->listen_fd);
    ::unlink(path.c_str());
    return os_error(path, "listen", err);
  }
  impl->wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (impl->wake_fd < 0) {
    const int err = errno;
    ::close(impl->listen_fd);
    ::unlink(path.c_str());
    return os_error(path, "eventfd", err);
  }
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] { raw->run(); });
  return std::unique_ptr<VirtualCanHub>(new VirtualCanHub(std::move(impl)));
}

VirtualCanHub::VirtualCanHub(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

VirtualCanHub::~VirtualCanHub() {
  impl_->stopping.store(true);
  (void)::eventfd_write(impl_->wake_fd, 1);
  impl_->thread.join();
  for (const auto& n : impl_->nodes) ::close(n.fd);
  ::close(impl_->listen_fd);
  ::close(impl_->wake_fd);
  ::unlink(impl_->config.path.c_str());
}

const std::string& VirtualCanHub::path() const { return impl_->config.path; }

std::size_t VirtualCanHub::node_count() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->nodes_accepted;
}

bool VirtualCanHub::wait_for_nodes(std::size_t n, std::chrono::milliseconds timeout) const {
  std::unique_lock lock(impl_->mutex);
  return impl_->nodes_changed.wait_for(lock, timeout, [&] { return impl_->nodes_accepted == n; });
}

VirtualCanHubStats VirtualCanHub::stats() const {
  return {impl_->received.load(), impl_->delivered.load(), impl_->dropped.load(), impl_->overflow.load()};
}

void VirtualCanHub::set_faults(const CanFaults& faults) {
  std::lock_guard lock(impl_->mutex);
  impl_->faults = faults;
  impl_->rng = Rng(faults.seed);
}

}  // namespace tlsbim::dev
