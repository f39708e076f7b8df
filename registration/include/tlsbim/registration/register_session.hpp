// The registration stage: scans in scanner frame + odometry priors -> T_world_scan per
// station, each placement verified or reported as not verifiable.
//
//  1. Every scan is conditioned (scan_conditioning.hpp: self-returns and non-finite points
//     out, levelled) and measured (noise, spacing); the session's thresholds follow from
//     the measurements (data_thresholds.hpp).
//  2. In driving order each station is matched to the one before it (then the one before
//     that) from the odometry over the legs between them: a yaw search, then a search sized
//     by the odometry's error model, then a global feature match (global_match.hpp).
//  3. Stations linked so form groups; groups are joined by their closest pairs (the same
//     searches), so a group that meets the rest through one doorway late is not lost.
//  4. Loop closures where the current poses predict an overlap (normal-aware, so the two
//     faces of a wall do not count), then the pose graph over every edge, dropping edges
//     that contradict the rest.
//  5. Verification: every edge passed the free-space test; a station in a cycle with the
//     anchor is verified by it; one hanging on a single edge (a bridge) only when that
//     match is unique (ICP started around it comes back to it, nothing else fits as well).
//     A placement that cannot be verified is reported with the reason, not merged.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/progress.hpp"
#include "tlsbim/registration/data_thresholds.hpp"
#include "tlsbim/registration/global_match.hpp"
#include "tlsbim/registration/icp.hpp"
#include "tlsbim/registration/overlap_graph.hpp"
#include "tlsbim/registration/pose_graph.hpp"
#include "tlsbim/registration/scan_conditioning.hpp"

namespace tlsbim::reg {

struct StationInput {
  int index = 0;                              // the session's station index
  Pose T_world_scan_prior = Pose::Identity();  // odometry
  std::string name;                           // for messages, e.g. "station 3 (scans/003.pcd)"
  std::optional<Inclination> inclination;     // the compensator's reading, when the session has one
};

// Loads station k's scan (position k in the input vector), scanner frame. Called once per
// station while registering (merge_registered reloads only for a grid finer than the kept one).
using ScanLoader = std::function<Result<PointCloud>(std::size_t k)>;

// Registration allocates and frees arrays of tens of MB per scan; glibc returns blocks that
// large to the kernel and faults them in again, a third of the stage's time on 2 cores.
// This keeps them in the heap (mallopt: mmap threshold 32 MB, no trimming below 1 GB). It
// changes the process's allocator: the program, not the library, decides to call it.
void keep_large_blocks_in_heap();

// A loader that keeps what `inner` loaded, up to budget_bytes of points.
ScanLoader make_caching_loader(ScanLoader inner, std::size_t budget_bytes);

struct RegistrationConfig {
  ConditioningConfig conditioning;
  IcpConfig icp;                      // levels, kernels and convergence are derived from the data when adapt_to_data
  OverlapConfig overlap;              // RMSE limit and free-space tolerances likewise
  PoseGraphConfig graph;
  GlobalMatchConfig global;
  bool adapt_to_data = true;
  double yaw_search_deg = 30.0;       // coarse yaw hypotheses around the prior of a new station
  double yaw_search_step_deg = 5.0;
  std::size_t max_candidates = 3;     // stations of the group a new station is tried against
  // ICP gates (IcpConfig::gate_m, gate_rel) for a new station, whose guess is the odometry
  // over one leg, and for loop closures, whose guess comes from registered poses.
  double new_station_gate_m = 0.5, new_station_gate_rel = 0.10;
  double loop_gate_m = 0.2, loop_gate_rel = 0.02;
  // The odometry's expected error, one sigma per leg of length d: distance_pct of d along and
  // across the leg, and a heading error of yaw_deg_per_m * d that also bends the leg sideways
  // by d * heading / 2 (the robot driver's wheel odometry). Compounded over the legs a
  // prediction spans, it sizes the wide search and gates the global match.
  double odometry_distance_pct = 2.0;
  double odometry_yaw_deg_per_m = 1.0;
  double wide_search_sigmas = 3.0;    // the wide search covers this many sigmas of heading and position
  double wide_search_step_m = 1.0;    // its translation hypotheses' spacing (the coarsest level reaches 1.0 m)
  double wide_search_max_m = 3.0;     // caps: translation radius, then yaw x translation hypotheses
  std::size_t wide_search_max_hypotheses = 500;
  bool global_search = true;          // a feature match where the odometry searches fail
  std::size_t join_candidates = 6;    // closest station pairs tried to join two groups
  // A join is refused when it puts two stations of the groups (not the pair that joins them)
  // in each other's free space beyond this many times the edges' own limit.
  double join_violation_factor = 2.0;
  std::size_t loop_first_level = 2;   // loop-closure pairs start at this ICP level (their guess is registered)
  std::size_t max_loop_edges_per_station = 8;
  // Verification of a station that hangs on one edge: ICP restarted this far around the match.
  double uniqueness_offset_m = 0.4, uniqueness_yaw_deg = 8.0;
  // A scan levelled by its dual-axis compensator keeps its z axis in the pose graph within
  // this sigma (survey scanners specify 1.5-7 arc seconds, 0.0004-0.002 deg; this leaves room
  // for a head that settles on its mount), where the pairs are less sure of their tilt: the
  // pose graph's rotation floor for the data (DataThresholds) at least 3 times this. Noisy
  // pairs tilt by a few hundredths of a degree and that adds up along a corridor; pairs of
  // clean scans are surer than the compensator, whose noise would only bend them. 0: never.
  double compensator_sigma_deg = 0.005;
  double uniqueness_score = 0.9;      // another solution with this share of the match's inliers makes it ambiguous
  // Free space refutes such a solution only where the pair's geometry pins the pose: ICP's
  // condition (smallest over largest eigenvalue of its information, per block) above this.
  // Along a corridor the match and its alternatives are all slides, and the free-space count
  // cannot say which slide is right (school floor at 1 deg steps: condition 2.7e-4).
  double uniqueness_min_condition = 1e-3;
  // The odometry refutes such a solution when the match lies within this many sigmas of it
  // (its error model above, along the chord between the stations and in yaw) and the other
  // solution at least this many sigmas farther out.
  double uniqueness_prior_sigmas = 3.0;
  double merge_voxel_m = 0.0;         // registered.pcd grid; 0 = from the data
  int threads = 0;                    // 0 = all cores
};

// What conditioning found in a scan (scan_conditioning.hpp), for poses.json and the console.
struct ScanReport {
  std::size_t input_points = 0, non_finite = 0, near_range = 0, mixed_pixels = 0, kept_points = 0;
  LevelSource level_source = LevelSource::none;
  double tilt_deg = 0.0;
  std::optional<double> level_disagreement_deg;
  double range_noise_mm = 0.0;        // at the scan's median range
  double angular_step_deg = 0.0;
  double median_range_m = 0.0;
  std::vector<std::string> notes;
};

struct StationResult {
  int index = 0;
  std::string name;
  bool registered = false;                     // placed and verified: part of the registered cloud
  bool placed = false;                         // a pose was found (registered, or unverified)
  Pose T_world_scan = Pose::Identity();        // meaningful when placed
  Pose T_world_scan_prior = Pose::Identity();
  Eigen::Matrix3d R_level_scan = Eigen::Matrix3d::Identity();
  std::size_t points = 0;
  std::string reason;                          // why not registered (not placed, or placed but unverified)
  std::string verification;                    // how the placement was verified
  ScanReport scan;
};

struct EdgeResult {
  int from = 0, to = 0;  // station indices; T_from_to = icp.T_target_source
  OverlapEdge edge;      // ICP result and free-space check
  EdgeResidual residual;  // after the pose graph; residual.kept = false: dropped as contradicted
};

// A scan as kept for the merge: the conditioned points in the levelled frame on a fine grid,
// with the number of raw points behind each (so that merging weighs them right).
struct KeptScan {
  PointCloud cloud_level;
  std::vector<std::uint32_t> counts;
  double voxel_m = 0.0;
};

struct SessionRegistration {
  std::vector<StationResult> stations;
  std::vector<EdgeResult> edges;         // the pose graph's edges
  std::vector<OverlapEdge> rejected;     // pairs tried and rejected, with the reason (station indices)
  int anchor = -1;                       // station index fixed as the world frame
  PoseGraphResult graph;
  SessionDataProfile data;               // what the scans measured
  DataThresholds thresholds;             // what registration derived from it
  std::vector<std::string> notes;        // session-wide findings (priors without odometry, groups left apart)
  std::vector<KeptScan> kept;            // per station (input order); empty clouds for unusable stations
  double min_range_m = 0.0;              // conditioning's minimum range (for scans merged from the loader)
  double seconds = 0.0;
  std::size_t registered_count() const;
  std::size_t placed_count() const;
};

Result<SessionRegistration> register_stations(const std::vector<StationInput>& stations, const ScanLoader& load,
                                              const RegistrationConfig& config, const ProgressOptions& progress = {});

// Every registered (verified) scan in the world frame, merged and voxel-filtered (weighted
// centroids). voxel_size <= 0: the registration's data-derived grid. From the kept scans,
// or from `load` again for a grid finer than theirs.
Result<PointCloud> merge_registered(const SessionRegistration& registration, const ScanLoader& load, double voxel_size,
                                    const ProgressOptions& progress = {}, int threads = 0);

}  // namespace tlsbim::reg
