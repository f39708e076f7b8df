// Private helper: the common thread splitting, under the names registration's sources use.
#pragma once

#include "tlsbim/common/parallel.hpp"

namespace tlsbim::reg::detail {

using tlsbim::parallel_for;
using tlsbim::resolve_threads;
using tlsbim::worker_count;

}  // namespace tlsbim::reg::detail
