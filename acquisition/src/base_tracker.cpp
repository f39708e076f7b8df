#include "base_tracker.hpp"

#include "tlsbim/common/log.hpp"
#include "tlsbim/devices/device_error.hpp"

namespace tlsbim::acq {

void BaseTracker::start_at(const Pose& T_world_base) {
  std::lock_guard lock(mutex_);
  anchor_.T_world_base = T_world_base;
  anchor_has_travel_ = false;
}

bool BaseTracker::resume_from_file() {
  auto a = anchor_file_.read();
  if (!a) return false;
  std::lock_guard lock(mutex_);
  anchor_ = *a;
  anchor_has_travel_ = true;
  return true;
}

Status BaseTracker::connect(std::chrono::milliseconds odometry_timeout) {
  auto opened = devices_.open_base();
  if (!opened) return std::move(opened).error();
  std::unique_ptr<dev::MobileBase> base = std::move(opened).value();
  if (Status s = base->enable(); !s) return s;
  if (base->state().system.error_code != 0) {
    // After a crash of the previous run the base's watchdog has fired (0x0200): clear it.
    if (Status s = base->clear_errors(); !s) return s;
  }
  if (!base->wait_for_state([](const dev::RobotBaseState& s) { return s.odometer.has_value(); }, odometry_timeout)) {
    return dev::device_error(dev::DeviceErrc::timeout, base->endpoint() + ": no odometry (0x311) from the base within " +
                                                           std::to_string(odometry_timeout.count()) + " ms");
  }
  const dev::RobotBaseState s = base->state();
  std::lock_guard lock(mutex_);
  // The base's wheel travel is cumulative, so the travel since the anchor places the new
  // driver's odometry frame in the world; the first connection of a session adopts it.
  const Pose T_world_base = anchor_has_travel_ ? advance(anchor_, *s.odometer, base->track_width()) : anchor_.T_world_base;
  T_world_odom_ = T_world_base * s.T_odom_base.inverse();
  anchor_ = {T_world_base, *s.odometer};
  anchor_has_travel_ = true;
  base_ = std::move(base);
  keeper_wake_.notify_all();
  return {};
}

void BaseTracker::drop() {
  std::lock_guard lock(mutex_);
  base_.reset();
}

dev::MobileBase* BaseTracker::base() const {
  std::lock_guard lock(mutex_);
  return base_.get();
}

Pose BaseTracker::T_world_base_now() const {
  std::lock_guard lock(mutex_);
  if (!base_) return anchor_.T_world_base;
  return T_world_odom_ * base_->state().T_odom_base;
}

Pose BaseTracker::T_world_odom() const {
  std::lock_guard lock(mutex_);
  return T_world_odom_;
}

Status BaseTracker::place(const Pose& T_world_base) {
  std::lock_guard lock(mutex_);
  // Not placed is not "placed": the caller must not journal a pose that was never applied.
  if (!base_) return make_error(Errc::invalid_argument, "placing the base: no base connected");
  const dev::RobotBaseState s = base_->state();
  if (!s.odometer) {
    return dev::device_error(dev::DeviceErrc::timeout, base_->endpoint() + ": placing the base: no odometry (0x311) received yet");
  }
  T_world_odom_ = T_world_base * s.T_odom_base.inverse();
  anchor_ = {T_world_base, *s.odometer};
  return anchor_file_.write(anchor_);
}

void BaseTracker::start_keeper() {
  {
    std::lock_guard lock(mutex_);
    keeper_stop_ = false;
  }
  keeper_.start(clock_, [this] { keep_anchor_fresh(); });
}

void BaseTracker::stop_keeper() {
  {
    std::lock_guard lock(mutex_);
    keeper_stop_ = true;
  }
  keeper_wake_.notify_all();
  keeper_.join();
}

void BaseTracker::keep_anchor_fresh() {
  using std::chrono::milliseconds;
  std::optional<dev::agx::Odometry> last;
  const auto moved = [&](const dev::RobotBaseState& s) {
    return s.odometer && (!last || last->left_mm != s.odometer->left_mm || last->right_mm != s.odometer->right_mm);
  };
  for (;;) {
    std::shared_ptr<dev::MobileBase> base;
    {
      std::unique_lock lock(mutex_);
      // No base (between a drop and the next connect): wait for one, or the stop.
      clock_.wait_for(lock, keeper_wake_, milliseconds(20), [&] { return keeper_stop_ || (base_ && anchor_has_travel_); });
      if (keeper_stop_) return;
      base = base_;
    }
    if (!base || !base->wait_for_state(moved, milliseconds(50))) continue;
    std::lock_guard lock(mutex_);
    if (base != base_ || !anchor_has_travel_) continue;
    const dev::RobotBaseState s = base->state();
    if (!s.odometer) continue;
    anchor_ = {T_world_odom_ * s.T_odom_base, *s.odometer};
    if (Status w = anchor_file_.write(anchor_); !w) spdlog::warn("{}", w.error().message);
    last = s.odometer;
  }
}

}  // namespace tlsbim::acq
