// Which furniture tags an RFID antenna on the robot reads, and how strongly. Log-distance
// path loss with a wall term; detection falls off logistically around the scene's
// rfid.read_range measured on the *effective* distance (walls make a tag look farther).
// Deterministic: a read round's draws depend only on (seed, round, tag).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "tlsbim/scene/building.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

struct RfidFieldConfig {
  Eigen::Vector3d antenna_in_base{0.0, 0.0, 0.80};  // antenna centre in the robot base frame
  double tag_height = 0.75;            // tags sit this far above their room's floor
  double rssi_at_1m_dbm = -40.0;       // free-space RSSI one metre from the antenna
  double path_loss_exponent = 2.0;     // n in -10 n log10(d)
  double shadowing_sigma_db = 2.0;     // Gaussian RSSI noise per read
  double detection_softness_m = 0.4;   // logistic width around read_range
  std::uint64_t seed = 0;              // 0: the scene's seed
};

struct TagLink {  // one tag seen from one antenna position, before any random draw
  std::string tag;          // as in the scene
  std::string fm_id;
  double distance = 0.0;    // antenna to tag, metres
  int walls = 0;            // walls the antenna-tag segment crosses (open doorways excluded)
  double effective_distance = 0.0;
  double detection_probability = 0.0;
  double mean_rssi_dbm = 0.0;
};

struct TagObservation {
  std::string tag;
  double rssi_dbm = 0.0;
  int antenna = 1;
};

class RfidField {
 public:
  explicit RfidField(const Scene& scene, RfidFieldConfig config = {});

  // Every tagged furniture item as seen from the antenna at T_world_base.
  std::vector<TagLink> links(const Eigen::Isometry3d& T_world_base) const;

  // One read round: the tags detected (scene order) with their drawn RSSI.
  std::vector<TagObservation> read(const Eigen::Isometry3d& T_world_base, std::uint64_t round) const;

  // Walls crossed by the segment a->b (z decides whether it passes a door's hole).
  int walls_crossed(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

 private:
  struct Tag {
    std::string id, fm_id;
    Eigen::Vector3d position;
  };
  std::vector<Opening> openings_;
  std::vector<WallFace> walls_;
  std::vector<Tag> tags_;
  RfidModel model_;
  RfidFieldConfig config_;
};

}  // namespace tlsbim::sim
