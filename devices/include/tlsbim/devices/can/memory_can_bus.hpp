// An in-process CAN bus: nodes are CanChannels whose frames reach every other node of the bus
// at once, in send order, with nothing between them (no socket, no hub thread). It is the
// virtual bus a driver and its simulated device share when both run on one VirtualClock:
// a frame sent in one tick is there for the next tick of the other side, every run the same.
// Each node holds up to `queue_frames` unread frames; a full queue drops the new frame for
// that node, as a controller's overrun does. Thread-safe.
#pragma once

#include <memory>
#include <string>

#include "tlsbim/devices/can/can_channel.hpp"

namespace tlsbim::dev {

class MemoryCanBus {
 public:
  explicit MemoryCanBus(std::string name = "memory", std::size_t queue_frames = 4096);
  ~MemoryCanBus();
  MemoryCanBus(const MemoryCanBus&) = delete;
  MemoryCanBus& operator=(const MemoryCanBus&) = delete;

  // A new node; it must not outlive the bus. Its name() is "mem:<bus>/<node>".
  std::unique_ptr<CanChannel> attach(const std::string& node);
  // Frames dropped because a node's queue was full.
  std::size_t overruns() const;

  struct Shared;

 private:
  std::shared_ptr<Shared> shared_;
};

}  // namespace tlsbim::dev
