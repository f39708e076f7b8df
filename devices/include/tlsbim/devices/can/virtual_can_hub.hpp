// The virtual CAN bus: a hub listening on an AF_UNIX SOCK_SEQPACKET socket path. Every
// datagram a node sends (one struct can_frame, 16 bytes) is copied to every other connected
// node, never back to the sender, datagram boundaries kept. The hub does not interpret the
// bytes (a garbage datagram travels like a frame; nodes reject it). It runs one thread with
// poll(), never blocks on a slow node (a full node loses the frame, counted), and stops
// cleanly on destruction. Fault injection: drop probability and added delay, seeded.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "tlsbim/common/error.hpp"

namespace tlsbim::dev {

struct CanFaults {
  double drop_probability = 0.0;            // each frame, before fan-out
  std::chrono::microseconds delay{0};       // added to every frame ...
  std::chrono::microseconds delay_jitter{0};  // ... plus uniform [0, jitter)
  std::uint64_t seed = 1;
  bool any() const { return drop_probability > 0.0 || delay.count() > 0 || delay_jitter.count() > 0; }
};

struct VirtualCanHubConfig {
  std::string path;                 // socket path; a stale socket file there is replaced
  std::size_t max_nodes = 32;       // further connections are refused (closed at once)
  std::size_t max_delayed = 4096;   // frames held for delay; beyond, frames are dropped
  std::size_t max_datagram = 72;    // longer datagrams are truncated to this (canfd_frame)
  CanFaults faults;
};

struct VirtualCanHubStats {
  std::uint64_t received = 0;   // datagrams read from nodes
  std::uint64_t delivered = 0;  // datagram copies written to nodes
  std::uint64_t dropped = 0;    // dropped by fault injection
  std::uint64_t overflow = 0;   // lost to a full node or a full delay queue
};

class VirtualCanHub {
 public:
  static Result<std::unique_ptr<VirtualCanHub>> start(const VirtualCanHubConfig& config);
  ~VirtualCanHub();  // stops the thread, closes every node, removes the socket file
  VirtualCanHub(const VirtualCanHub&) = delete;
  VirtualCanHub& operator=(const VirtualCanHub&) = delete;

  const std::string& path() const;
  std::size_t node_count() const;
  // True once exactly `n` nodes are connected (accepted, not yet gone), false after `timeout`.
  bool wait_for_nodes(std::size_t n, std::chrono::milliseconds timeout) const;
  VirtualCanHubStats stats() const;
  void set_faults(const CanFaults& faults);  // takes effect for the next frame

  struct Impl;

 private:
  explicit VirtualCanHub(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::dev
