#include "tlsbim/scene/scanner_profiles.hpp"

namespace tlsbim::sim {
namespace {

struct Profile {
  ScannerProfileInfo info;
  double step_deg;
  double range_noise, range_noise_per_m;
  bool mixed_pixels;
  double tilt_deg;
  bool self_returns;
  double wall_bow;
  double dropout_intensity, dropout_probability;
};

// The noisy and rough profiles are what real scans of indoor sites look like: 1-15 mm of
// range noise, 0.5-1 deg steps (30-90 mm between points on walls 3-5 m away), an
// unlevelled head, a ring of platform returns, walls that bulge by a few mm, lost returns
// on dark or grazing surfaces.
const std::vector<Profile>& table() {
  static const std::vector<Profile> profiles = {
      {{"default", "0.2 deg steps, 2 mm + 0.1 mm/m noise, mixed pixels, level, no self-returns"},
       0.2, 0.002, 0.0001, true, 0.0, false, 0.0, 0.0, 0.0},
      {{"dense", "0.14 deg steps (twice the default density), default noise"}, 0.14, 0.002, 0.0001, true, 0.0, false, 0.0, 0.0, 0.0},
      {{"sparse", "0.5 deg steps (30 mm between points at 3.5 m), 10 mm noise, 1 deg tilt, self-returns, dropouts"},
       0.5, 0.010, 0.0002, true, 1.0, true, 0.003, 0.12, 0.7},
      {{"noisy", "1 deg steps, 10 mm noise, 1 deg tilt, self-returns, walls bowed by 5 mm, dropouts on dark returns"},
       1.0, 0.010, 0.0002, true, 1.0, true, 0.005, 0.12, 0.7},
      {{"rough", "1 deg steps, 15 mm noise, 2 deg tilt, self-returns, walls bowed by 5 mm, dropouts on dark returns"},
       1.0, 0.015, 0.0003, true, 2.0, true, 0.005, 0.15, 0.8},
  };
  return profiles;
}

}  // namespace

const std::vector<ScannerProfileInfo>& scanner_profiles() {
  static const std::vector<ScannerProfileInfo> infos = [] {
    std::vector<ScannerProfileInfo> v;
    for (const auto& p : table()) v.push_back(p.info);
    return v;
  }();
  return infos;
}

Status apply_scanner_profile(const std::string& name, ScannerModel& s) {
  for (const auto& p : table()) {
    if (p.info.name != name) continue;
    s.profile = name;
    s.horizontal_step_deg = s.vertical_step_deg = p.step_deg;
    s.range_noise = p.range_noise;
    s.range_noise_per_m = p.range_noise_per_m;
    s.mixed_pixels = p.mixed_pixels;
    s.tilt_deg = p.tilt_deg;
    s.self_returns = p.self_returns ? std::optional<SelfReturns>(SelfReturns{}) : std::nullopt;
    s.wall_bow = p.wall_bow;
    s.dropout_intensity = p.dropout_intensity;
    s.dropout_probability = p.dropout_probability;
    return {};
  }
  std::string known;
  for (const auto& p : table()) known += (known.empty() ? "" : ", ") + p.info.name;
  return make_error(Errc::invalid_argument, "unknown scanner profile '" + name + "' (known: " + known + ")");
}

}  // namespace tlsbim::sim
