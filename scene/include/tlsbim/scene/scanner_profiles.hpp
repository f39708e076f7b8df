// Scanner profiles: named sets of what a TLS measures like (angular steps, range noise,
// tilt, self-returns, non-flat walls, dropouts, mixed pixels), so that every stage is tried
// on data unlike the simulator's default: noisier, sparser, denser, tilted, cluttered by the
// platform. A scene selects one (`scanner: {profile: noisy}`, its other keys override it)
// and the command line can replace it (`--scanner-profile`). Height, field of view and
// maximum range belong to the station and are not part of a profile.
#pragma once

#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/scene/scene.hpp"

namespace tlsbim::sim {

struct ScannerProfileInfo {
  std::string name;
  std::string summary;  // one line for `tlsbim scenes` and the docs
};

// default, dense, sparse, noisy, rough (docs/tls-simulator.md lists their values).
const std::vector<ScannerProfileInfo>& scanner_profiles();

// Sets the profile's fields of `scanner`; an unknown name is an error listing the known ones.
Status apply_scanner_profile(const std::string& name, ScannerModel& scanner);

}  // namespace tlsbim::sim
