// Where the base is in the plan frame, carried across reconnects and process restarts. A
// driver's odometry starts at identity when it starts; the base's wheel travel (0x311) is
// cumulative and outlives the driver. An anchor is a plan-frame pose with the travel it was
// taken at, so that the travel since then places a new driver's odometry in the plan frame.
#pragma once

#include <filesystem>
#include <optional>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/robot/agilex_codec.hpp"

namespace tlsbim::acq {

struct OdometryAnchor {
  Pose T_world_base = Pose::Identity();
  dev::agx::Odometry odometer;  // the wheel travel at T_world_base
};

// The pose after the wheel travel from the anchor's reading to `now`, as one arc of
// differential-drive odometry (heading change (dr - dl) / track exactly; the position assumes
// a constant curvature, so the anchor is kept fresh while the base moves). Counters wrap.
Pose advance(const OdometryAnchor& anchor, const dev::agx::Odometry& now, double track_width_m);

// SESSION/robot_pose.json: the anchor, rewritten in place as one pwrite of a fixed-size
// record, which a killed process either made whole or not at all.
class AnchorFile {
 public:
  explicit AnchorFile(std::filesystem::path path) : path_(std::move(path)) {}
  ~AnchorFile();
  AnchorFile(const AnchorFile&) = delete;
  AnchorFile& operator=(const AnchorFile&) = delete;

  std::optional<OdometryAnchor> read() const;  // nullopt: none yet, or unreadable
  Status write(const OdometryAnchor& anchor);
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

}  // namespace tlsbim::acq
