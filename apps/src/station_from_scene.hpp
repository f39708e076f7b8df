// A station config that names a scene (scene_file) takes from it what it leaves out: the
// plan, the start pose, the scan program and the head's mounting (tlsbim scan, tlsbim demo).
#pragma once

#include "tlsbim/acquisition/station_config.hpp"
#include "tlsbim/common/error.hpp"

namespace tlsbim::app {

Status complete_from_scene(acq::StationConfig& config);

}  // namespace tlsbim::app
