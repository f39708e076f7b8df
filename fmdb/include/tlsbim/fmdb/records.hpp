// What the FM database holds (issue 13; seed 002, "Modeling of furniture"): the record of
// each tagged item, the model it is an instance of with the discriminatory geometry the
// recognisers look for, inventory runs and the sightings of items in them.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "tlsbim/common/mesh.hpp"

namespace tlsbim::fmdb {

// The classes the recognisers know, by their names in the database.
inline const std::vector<std::string>& furniture_classes() {
  static const std::vector<std::string> classes = {"table", "chair", "wardrobe", "basket"};
  return classes;
}

// Discriminatory geometry per class (seed 002): the numbers a recogniser compares with what
// it finds. Metres; unused fields stay 0 / empty.
struct Geometry {
  double length = 0.0, width = 0.0, height = 0.0;  // table top, wardrobe box, basket box section
  double thickness = 0.0;                          // table top
  int legs = 0;                                    // table, discrete chair
  double leg = 0.0;                                // leg section (square side)
  std::string pattern;                             // chair: discrete | continuous
  int arms = 0;                                    // continuous chair: star arms
  double arm_length = 0.0;
  double seat_length = 0.0, seat_width = 0.0, seat_height = 0.0, back_height = 0.0;
  std::string section;                             // basket: circle | box
  double radius = 0.0;                             // basket: circle
};

// A furniture model: its class, geometry and mesh in the item frame (origin at the footprint's
// centre on the floor, x along the model's length, z up).
struct ModelRecord {
  std::string name;
  std::string cls;
  Geometry geometry;
  TriangleMesh mesh;
};

// One tagged item (a COBie component): FM id, RFID tag (EPC, hex), class, model, room, status.
struct ItemRecord {
  std::string fm_id;
  std::string tag;
  std::string cls;
  std::string model;
  std::string room;
  std::string status = "in use";
};

struct RunRecord {
  std::int64_t id = 0;
  std::string started;  // ISO 8601, UTC
  std::string site;     // the scene or site name
  std::string session;  // the session directory it was made from
};

// An item seen in a run: where, how well the model fitted, and when.
struct Sighting {
  std::int64_t run = 0;
  std::string fm_id;
  std::string room;
  Eigen::Isometry3d T_world_item = Eigen::Isometry3d::Identity();
  double d_cm = 0.0;     // mean distance of the model's vertices to the cloud
  double p_pct = 0.0;    // share of them within 2.5 cm
  double score = 0.0;    // the recogniser's own criterion
  std::string time;      // ISO 8601, UTC
};

}  // namespace tlsbim::fmdb
