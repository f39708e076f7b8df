// Room structure from a registered point cloud (Valero, Adan & Bosche, "Modeling of room
// structure"): floor and ceiling slabs of the voxel space, rooms, walls by top-view Hough +
// RANSAC, volumetric walls between rooms, B-Rep with topology, interior columns.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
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

// What the cloud measures about itself (surface_statistics.hpp) and the sizes the structure
// stage derives from it, when StructureConfig::adapt_to_data; the fixed values otherwise.
//   top-view pixel     = clamp(0.4 s90, 2 cm, 5 cm)            (s90: the sparse end of the point spacing)
//   ceiling gaps       = clamp(3 s90, 4 cm, 25 cm)              closed between scan lines (s90 is the sparse end
//                                                               of what patches measure; far surfaces are sparser)
//   wall-top barrier   = clamp(2 s90, 2 cm, 15 cm)              bridges gaps along a wall's top
//   wall cells         = clamp(max(5 cm, 3 s90, 12 sigma), 5 cm, 30 cm), depth max(3 cm, 4 sigma)
//                        (a cell is flat when lambda_min < 0.1 lambda_mid: its side must exceed ~11 sigma)
//   wall bands         = max(12 cm, 6 sigma) in front, max(5 cm, 4 sigma) behind
//   column fit RMS     = max(1 cm, 2.5 sigma)
//   slab clearance     = max(3 cm, 3 sigma)                     wall points start this far off the floor and ceiling
struct StructureScale {
  double noise_m = 0.0;          // across the surfaces (planar patches of the cloud)
  double spacing_m = 0.0, spacing_p90_m = 0.0;
  double pixel_m = 0.02;
  double ceiling_gap_m = 0.04;
  double wall_top_gap_m = 0.02;
  double wall_cell_m = 0.05, wall_cell_depth_m = 0.03;
  double wall_band_inside_m = 0.12, wall_band_outside_m = 0.05;
  double column_max_fit_rms_m = 0.01;
  double slab_clearance_m = 0.03;
  std::string summary() const;
};

struct StructureConfig {
  double voxel_size = 0.0;            // epsilon; 0 = fit to the scanner noise (6 sigma of the floor slab)
  double pixel_size = 0.02;           // top-view image resolution (the finest; sparse clouds get coarser)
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
  // Walls above door and window heads bound the rooms: points this far below the ceiling.
  double wall_top_band_m = 0.30;
  // A horizontal layer whose points lie this close (horizontally) to the scan stations is the
  // platform's own returns, never a floor or a ceiling.
  double self_return_radius_m = 1.2;
  // The thresholds of extract_structure's steps (seed 002, "Modeling of room structure"),
  // named; the defaults are the values the accuracy tests hold to.
  double top_view_margin_m = 0.6;                 // the top-view grid reaches this beyond the ceiling's extent
  double max_top_view_cells = 60e6;               // a larger grid is refused: not one storey
  std::size_t slab_fit_max_points = 2'000'000;    // a room's floor and ceiling are fitted to a strided subset
  double column_zone_inset_m = 0.15;              // columns are searched this far inside a room's boundary ...
  double column_slice_top_m = 0.05;               // ... in the slice from this far below the ceiling ...
  double column_slice_bottom_m = 0.35;            // ... to this far
  double wall_band_extension_m = 0.30;            // a wall's point band reaches this beyond its top-view line
  double wall_search_beyond_m = 1.0;              // a line with no wall surface in its band looks for one up to
                                                  // max(this, 3 ceiling gaps) beyond it, a ceiling gap at a time
                                                  // (a far, sparse ceiling stops the top view short of its wall)
  double collinear_angle_deg = 5.0;               // neighbouring wall planes this parallel ...
  double collinear_offset_pixels = 3.0;           // ... and within max(this many pixels,
  double collinear_offset_sigmas = 4.0;           //     this many noise sigmas) of each other are one wall
  double wall_end_max_angle_deg = 45.0;           // a shorter line drawn up to this far askew of its neighbour is
                                                  // that wall's end when its band lies on the neighbour's plane
  double corner_angle_deg = 3.0;                  // the neighbours of an unbacked line meet at more than this ...
  double corner_reach_m = 0.5;                    // ... within half its length plus max(this,
  double corner_reach_fraction = 0.1;             //     this fraction of its length): the line goes
  double min_corner_angle_deg = 5.0;              // consecutive walls meeting flatter than this leave the outline open
  double axis_alignment_sigmas = 3.0;             // a wall whose direction lies within this many sigmas of its own fit
                                                  // from the storey's axes is aligned with them (seed 000's Manhattan
                                                  // fitting, where the data cannot tell); 0: never
  double volumetric_angle_deg = 3.0;              // faces of two rooms anti-parallel within this ...
  double min_wall_thickness = 0.03;               // ... min_wall_thickness..max_wall_thickness apart ...
  double min_volumetric_overlap_m = 0.20;         // ... and overlapping this much are one volumetric wall
  double column_surface_tolerance_m = 0.02;       // points this close to a column candidate's surface support it
  std::size_t column_band_min_points = 20;        // a height band (of 4) with this many supports has seen it
  int column_min_bands = 3;                       // a column stands where this many of its 4 bands have seen it
  bool adapt_to_data = true;          // StructureScale from the cloud; false: the fixed values above
  bool vertical_walls = true;         // wall planes fitted vertical (the top view's lines); false: free 3D planes
  int threads = 0;                    // 0 = all cores
  std::uint64_t seed = 1;             // RANSAC sampling
};

// The sizes for this cloud (StructureScale's rules), or the fixed ones when !adapt_to_data.
StructureScale structure_scale(const PointCloud& cloud_world, const StructureConfig& config);

// `cloud_world`: the registered cloud; `stations_world`: scanner positions, which seed the
// rooms (a region without a station is not reported as a room).
Result<BuildingModel> extract_structure(const PointCloud& cloud_world, const std::vector<Eigen::Vector3d>& stations_world,
                                        const StructureConfig& config = {});

}  // namespace tlsbim::proc
