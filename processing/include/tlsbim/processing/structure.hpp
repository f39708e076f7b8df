// Room structure from a registered point cloud (Valero, Adan & Bosche, "Modeling of room
// structure"): floor and ceiling slabs of the voxel space, rooms, walls by top-view Hough +
// RANSAC, volumetric walls between rooms, B-Rep with topology, interior columns.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {

// DIN 18202:2013 Table 3 flatness tolerances, by line: 5 unfinished walls, 6 finished walls,
// 7 finished walls with increased requirements.
enum class FlatnessClass { line5 = 5, line6 = 6, line7 = 7 };

// Limit value [m] for a measuring-point distance [m] (linear between the table's columns).
double din18202_tolerance(FlatnessClass c, double measuring_distance);

struct StructureConfig {
  double voxel_size = 0.0;            // epsilon; 0 = fit to the scanner noise (6 sigma of the floor slab)
  double pixel_size = 0.02;           // top-view image resolution
  FlatnessClass flatness = FlatnessClass::line6;
  // Measuring-point distance at which the flatness tolerance is read: the inlier threshold
  // judges local flatness (1 m: 5 mm for line 6), never below 3 sigma of the measured noise.
  double flatness_measuring_distance = 1.0;
  double normal_tolerance_deg = 15.0; // RANSAC normal constraint
  int ransac_iterations = 1000;
  double min_wall_length = 0.30;
  double wall_band_inside = 0.12;     // points considered for a wall: this far into the room ...
  double wall_band_outside = 0.05;    // ... and this far behind the top-view boundary
  double min_room_area = 1.0;         // m^2
  double max_wall_thickness = 0.6;    // faces of two rooms closer than this form one wall
  double column_max_fit_rms = 0.01;
  double column_min_size = 0.08;
  double column_max_size = 1.5;
  std::uint64_t seed = 1;             // RANSAC sampling
};

// `cloud_world`: the registered cloud; `stations_world`: scanner positions, which seed the
// rooms (a region without a station is not reported as a room).
Result<BuildingModel> extract_structure(const PointCloud& cloud_world, const std::vector<Eigen::Vector3d>& stations_world,
                                        const StructureConfig& config = {});

}  // namespace tlsbim::proc
