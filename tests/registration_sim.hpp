// Simulated scanning sessions for the registration tests, in process (sim::SessionSimulation):
// the scene is ray-cast station by station on demand (a ScanLoader) with the poses, odometry
// and per-station seeds `tlsbim demo` uses, so no scan needs to be kept in memory or on disk.
// driven_priors() replaces the odometry by that of a robot driven leg by leg, whose heading
// error bends each leg (the priors `tlsbim scan` gets from the robot driver).
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/random.hpp"
#include "tlsbim/registration/register_session.hpp"
#include "tlsbim/scene/scanner_profiles.hpp"
#include "tlsbim/scene/scene_loader.hpp"
#include "tlsbim/simulators/simulated_session.hpp"

namespace tlsbim::test {

struct SimulatedSession {
  sim::Scene scene;
  std::shared_ptr<sim::SessionSimulation> simulation;
  std::uint64_t seed = 0;
  std::vector<Pose> T_world_scan_true;
  std::vector<reg::StationInput> stations;  // with the odometry priors and the compensator's readings

  // Station k's scan in the scanner frame.
  PointCloud scan(std::size_t k) const { return simulation->scan(k); }
  reg::ScanLoader loader() const {
    return [this](std::size_t k) -> Result<PointCloud> { return scan(k); };
  }
};

// A scene (loaded) at a seed: the stops, the odometry and the noise follow the seed.
inline Result<SimulatedSession> simulate_session(sim::Scene scene, std::uint64_t seed) {
  SimulatedSession s;
  auto simulation = sim::SessionSimulation::create(scene, seed);
  if (!simulation) return std::move(simulation).error();
  s.simulation = std::make_shared<sim::SessionSimulation>(std::move(simulation).value());
  s.scene = std::move(scene);
  s.seed = seed;
  for (std::size_t k = 0; k < s.simulation->size(); ++k) {
    const sim::SimulatedStation& station = s.simulation->station(k);
    s.T_world_scan_true.push_back(station.T_world_scan_true);
    s.stations.push_back({static_cast<int>(k), station.T_world_scan_odometry, "station " + std::to_string(k), station.inclination});
  }
  return s;
}

// The session's scans merged at their true poses (the structure, openings and furniture
// stages measured alone), with the scanner positions.
struct Merged {
  PointCloud cloud_world;
  std::vector<Eigen::Vector3d> stations;
};
inline Merged merge_at_true_poses(const SimulatedSession& s) {
  Merged m;
  for (std::size_t k = 0; k < s.T_world_scan_true.size(); ++k) {
    m.cloud_world.append(transformed(s.scan(k), s.T_world_scan_true[k]));
    m.stations.push_back(s.T_world_scan_true[k].translation());
  }
  return m;
}

// Loads a scene by name or path; `profile` (scanner_profiles.hpp) and then step_deg override
// its scanner; `seed` its seed.
inline Result<SimulatedSession> simulate_session(const std::string& scene_name, std::optional<double> step_deg = std::nullopt,
                                                 const std::string& profile = "", std::optional<std::uint64_t> seed = std::nullopt) {
  auto path = sim::find_scene(scene_name);
  if (!path) return std::move(path).error();
  auto scene = sim::load_scene(*path);
  if (!scene) return std::move(scene).error();
  if (!profile.empty()) {
    if (Status st = sim::apply_scanner_profile(profile, scene->scanner); !st) return st.error();
  }
  if (step_deg) scene->scanner.horizontal_step_deg = scene->scanner.vertical_step_deg = *step_deg;
  const std::uint64_t s = seed.value_or(scene->seed);
  return simulate_session(std::move(scene).value(), s);
}

// Odometry of a robot driven station to station (the AgileX driver integrating wheel
// odometry): on each leg of length d the heading error grows to eps ~ N(0, (yaw_deg_per_m * d)^2)
// by the station, so the leg bends: besides distance_pct of d per axis (along and across
// the leg), the position is off sideways by d * eps / 2. Legs are independent; the priors
// compound them from station 0's true pose (station 0 is the registration's world frame,
// so its own prior error would not matter). Measured on the school floor through the
// devices: relative errors up to 0.8 m and 11 deg on a 7 m leg, 0.1-0.4 m and 2-10 deg
// typically, i.e. this model at 1 deg/m and 2 %.
struct LegDrift {
  double distance_pct = 2.0;
  double yaw_deg_per_m = 1.0;
  std::uint64_t seed = 1;
};

inline std::vector<reg::StationInput> driven_priors(const SimulatedSession& s, const LegDrift& drift) {
  Rng rng(derive_seed(drift.seed, 0xD71F7ull));
  const double sigma_rel = drift.distance_pct / 100.0;
  const double sigma_yaw_per_m = drift.yaw_deg_per_m * 3.14159265358979323846 / 180.0;
  std::vector<reg::StationInput> stations = s.stations;
  if (stations.empty()) return stations;
  stations[0].T_world_scan_prior = s.T_world_scan_true[0];
  for (std::size_t k = 1; k < stations.size(); ++k) {
    const Pose T_leg_true = s.T_world_scan_true[k - 1].inverse() * s.T_world_scan_true[k];  // in station k-1's frame
    const Eigen::Vector3d t = T_leg_true.translation();
    const double d = std::hypot(t.x(), t.y());
    const Eigen::Vector3d along = d > 1e-6 ? Eigen::Vector3d(t.x() / d, t.y() / d, 0.0) : Eigen::Vector3d::UnitX();
    const Eigen::Vector3d across = Eigen::Vector3d::UnitZ().cross(along);
    const double eps = sigma_yaw_per_m * d * rng.normal();
    Pose T_leg = T_leg_true;
    T_leg.translation() += sigma_rel * d * rng.normal() * along + (sigma_rel * d * rng.normal() + 0.5 * d * eps) * across;
    T_leg.linear() = Eigen::AngleAxisd(eps, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T_leg_true.linear();
    Pose prior = stations[k - 1].T_world_scan_prior * T_leg;
    prior.translation().z() = s.T_world_scan_true[k].translation().z();  // the base knows the floor it stands on
    stations[k].T_world_scan_prior = prior;
  }
  return stations;
}

}  // namespace tlsbim::test
