// Wall openings (Valero, Adan & Bosche, "Modeling of wall openings"; seed 004, "Opening
// detection from ray-tracing"): per wall an image in wall coordinates labelled occupied /
// empty / occluded by casting the stations' rays, empty regions bounded by the profile
// signatures of moldings (Fig. 9) or recesses (Fig. 10), classified door / window / passage.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {

// One wall's image: u along the wall from its start, v up from the room's floor.
struct WallImage {
  enum Label : std::uint8_t { unseen = 0, occupied = 1, empty = 2, occluded = 3 };
  std::string wall;
  double cell = 0.0;  // m
  int cols = 0, rows = 0;
  std::vector<std::uint8_t> labels;  // rows * cols, row 0 at the floor
  Label at(int col, int row) const { return static_cast<Label>(labels[static_cast<std::size_t>(row * cols + col)]); }
};

struct OpeningsConfig {
  double cell_size = 0.0;        // image cell; 0 = from the point spacing (1.5 s90, 1 cm .. 8 cm)
  double min_width = 0.30;       // narrower empty regions are gaps, not openings
  double min_height = 0.30;
  double door_sill_max = 0.06;   // an opening whose bottom is this close to the floor reaches it
  double max_wall_thickness = 0.6;
  double molding_max_depth = 0.05;  // a frame standing proud of the wall by more is furniture
  int threads = 0;
};

struct OpeningsResult {
  std::vector<WallImage> images;  // one per modelled wall, in model.walls order
  double seconds = 0.0;
};

// Finds the openings of every wall of `model` and adds them to model.openings (with the
// room links doors and passages give to model.room_links, and notes for what was rejected).
// `stations_world`: the scanner positions the cloud was seen from.
OpeningsResult find_openings(const PointCloud& cloud_world, const std::vector<Eigen::Vector3d>& stations_world,
                             BuildingModel& model, const OpeningsConfig& config = {});

// The wall image's cell for this model: 1.5 times the sparse end of the point spacing,
// 1 cm .. 8 cm (OpeningsConfig::cell_size = 0).
double opening_cell_size(const BuildingModel& model);

// Cuts model.openings into the room B-Reps (brep.hpp's pockets), from the rooms' plain
// B-Reps; a room whose B-Rep would fail the topology check keeps its plain one, with a note.
void cut_openings_into_breps(BuildingModel& model);

// The room's floor height at the wall's middle: v = 0 of its wall coordinates.
double wall_floor_z(const BuildingModel& model, const Wall& wall);

// The opening's centre in the world (on its wall's plane).
Eigen::Vector3d opening_center(const BuildingModel& model, const Opening& opening);

}  // namespace tlsbim::proc
