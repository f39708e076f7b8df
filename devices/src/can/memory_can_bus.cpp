#include "tlsbim/devices/can/memory_can_bus.hpp"

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <vector>

namespace tlsbim::dev {

struct MemoryCanBus::Shared {
  struct Node {
    std::string name;
    std::deque<can_frame> queue;
  };
  std::string name;
  std::size_t queue_frames = 0;
  std::mutex mutex;
  std::condition_variable arrived;
  std::vector<std::shared_ptr<Node>> nodes;
  std::size_t overruns = 0;
};

namespace {

class MemoryCanNode final : public CanChannel {
 public:
  MemoryCanNode(std::shared_ptr<MemoryCanBus::Shared> bus, std::shared_ptr<MemoryCanBus::Shared::Node> node)
      : bus_(std::move(bus)), node_(std::move(node)) {}
  ~MemoryCanNode() override {
    std::lock_guard lock(bus_->mutex);
    std::erase(bus_->nodes, node_);
  }

  Status send(const can_frame& frame, std::chrono::milliseconds) override {
    if (frame.len > CAN_MAX_DLEN) {
      return device_error(DeviceErrc::bad_frame, name() + ": frame of " + std::to_string(frame.len) + " data bytes (CAN allows 8)");
    }
    {
      std::lock_guard lock(bus_->mutex);
      for (auto& other : bus_->nodes) {
        if (other == node_) continue;
        if (other->queue.size() >= bus_->queue_frames) {
          ++bus_->overruns;
          continue;
        }
        other->queue.push_back(frame);
      }
    }
    bus_->arrived.notify_all();
    return {};
  }

  Result<can_frame> receive(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(bus_->mutex);
    const auto arrived = [&] { return !node_->queue.empty(); };
    // A tick polls with no timeout: answer at once, without a timed wait's system call.
    if (timeout.count() <= 0 ? !arrived() : !bus_->arrived.wait_for(lock, timeout, arrived)) {
      return device_error(DeviceErrc::timeout, name() + ": no frame within " + std::to_string(timeout.count()) + " ms");
    }
    const can_frame frame = node_->queue.front();
    node_->queue.pop_front();
    return frame;
  }

  std::string name() const override { return "mem:" + bus_->name + "/" + node_->name; }
  Status reconnect() override { return {}; }  // nothing to lose: the bus is this process

 private:
  std::shared_ptr<MemoryCanBus::Shared> bus_;
  std::shared_ptr<MemoryCanBus::Shared::Node> node_;
};

}  // namespace

MemoryCanBus::MemoryCanBus(std::string name, std::size_t queue_frames) : shared_(std::make_shared<Shared>()) {
  shared_->name = std::move(name);
  shared_->queue_frames = std::max<std::size_t>(queue_frames, 1);
}

MemoryCanBus::~MemoryCanBus() = default;

std::unique_ptr<CanChannel> MemoryCanBus::attach(const std::string& node) {
  auto n = std::make_shared<Shared::Node>();
  n->name = node;
  {
    std::lock_guard lock(shared_->mutex);
    shared_->nodes.push_back(n);
  }
  return std::make_unique<MemoryCanNode>(shared_, std::move(n));
}

std::size_t MemoryCanBus::overruns() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->overruns;
}

}  // namespace tlsbim::dev
