// The registration stage: scans in scanner frame + odometry priors -> T_world_scan per
// station. Stations are added in driving order, each registered against already registered
// neighbours from the prior carried along the path (so a drifting odometry is trusted only
// over one leg); then every other overlapping pair becomes an edge, and the pose graph over
// all edges, first registered station fixed, gives the final poses. A scan that overlaps
// nothing is reported unregistered, never forced into place.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/progress.hpp"
#include "tlsbim/registration/icp.hpp"
#include "tlsbim/registration/overlap_graph.hpp"
#include "tlsbim/registration/pose_graph.hpp"

namespace tlsbim::reg {

struct StationInput {
  int index = 0;                              // the session's station index
  Pose T_world_scan_prior = Pose::Identity();  // odometry
  std::string name;                           // for messages, e.g. "station 3 (scans/003.pcd)"
};

// Loads station k's scan (position k in the input vector), scanner frame. Called once per
// station while registering, and again by merge_registered.
using ScanLoader = std::function<Result<PointCloud>(std::size_t k)>;

// Registration allocates and frees arrays of tens of MB per scan; glibc returns blocks that
// large to the kernel and faults them in again, a third of the stage's time on 2 cores.
// This keeps them in the heap (mallopt: mmap threshold 32 MB, no trimming below 1 GB). It
// changes the process's allocator: the program, not the library, decides to call it.
void keep_large_blocks_in_heap();

// A loader that keeps what `inner` loaded, up to budget_bytes of points, so that
// merge_registered does not read the scans a second time.
ScanLoader make_caching_loader(ScanLoader inner, std::size_t budget_bytes);

struct RegistrationConfig {
  IcpConfig icp;
  OverlapConfig overlap;
  PoseGraphConfig graph;
  double yaw_search_deg = 30.0;       // coarse yaw hypotheses around the prior of a new station
  double yaw_search_step_deg = 5.0;
  std::size_t max_candidates = 3;     // registered neighbours tried for a new station
  // ICP gates (IcpConfig::gate_m, gate_rel) for a new station, whose guess is the odometry
  // over one leg, and for loop closures, whose guess comes from registered poses.
  double new_station_gate_m = 0.5, new_station_gate_rel = 0.10;
  double loop_gate_m = 0.2, loop_gate_rel = 0.02;
  // The odometry's expected error, one sigma per leg of length d: distance_pct of d along and
  // across the leg, and a heading error of yaw_deg_per_m * d that also bends the leg sideways
  // by d * heading / 2 (the robot driver's wheel odometry). Compounded over the legs a
  // prediction spans, it sizes the wide search for a station the standard one failed.
  double odometry_distance_pct = 2.0;
  double odometry_yaw_deg_per_m = 1.0;
  double wide_search_sigmas = 3.0;    // the wide search covers this many sigmas of heading and position
  double wide_search_step_m = 1.0;    // its translation hypotheses' spacing (the coarsest level reaches 1.0 m)
  // Bounds on its cost (a light coarse ICP run of a few ms per hypothesis): the translation
  // radius is capped, then shrunk until yaw x translation hypotheses fit the budget.
  double wide_search_max_m = 3.0;
  std::size_t wide_search_max_hypotheses = 500;
  std::size_t wide_search_candidates = 2;  // neighbours it is tried against
  std::size_t loop_first_level = 1;   // loop-closure pairs skip the coarsest ICP level
  double merge_voxel_m = 0.004;       // registered.pcd grid
  int threads = 0;                    // 0 = all cores
};

struct StationResult {
  int index = 0;
  std::string name;
  bool registered = false;
  Pose T_world_scan = Pose::Identity();        // meaningful only when registered
  Pose T_world_scan_prior = Pose::Identity();
  std::size_t points = 0;
  std::string reason;                          // why not registered
};

struct EdgeResult {
  int from = 0, to = 0;  // station indices; T_from_to = icp.T_target_source
  OverlapEdge edge;      // ICP result and free-space check
  EdgeResidual residual;  // after the pose graph; residual.kept = false: dropped as contradicted
};

struct SessionRegistration {
  std::vector<StationResult> stations;
  std::vector<EdgeResult> edges;         // the pose graph's edges
  std::vector<OverlapEdge> rejected;     // pairs tried and rejected, with the reason (station indices)
  int anchor = -1;                       // station index fixed as the world frame
  PoseGraphResult graph;
  double seconds = 0.0;
  std::size_t registered_count() const;
};

Result<SessionRegistration> register_stations(const std::vector<StationInput>& stations, const ScanLoader& load,
                                              const RegistrationConfig& config, const ProgressOptions& progress = {});

// Every registered scan in the world frame, merged and voxel-filtered (centroids).
Result<PointCloud> merge_registered(const SessionRegistration& registration, const ScanLoader& load, double voxel_size,
                                    const ProgressOptions& progress = {}, int threads = 0);

}  // namespace tlsbim::reg
