// Mixed pixels: where the beam straddles a depth edge, a TLS returns a range between the near
// and the far surface, a point that lies on neither (Tang, Huber & Akinci 2007 call them the
// largest systematic error of phase-based scanners). They bias every registration near an
// edge, so they are found and dropped before anything else looks at the scan.
//
// The scan is put back on its angular grid (rows of azimuth, columns of elevation, the steps
// measured from the points' own order). A point strictly inside a depth jump between the two
// grid neighbours of its row or its column (a jump apart, off both by more than the noise,
// and off the plane through them), which no side supports, continues no surface: a mixed
// pixel. A side supports it when its nearer neighbour's range (a surface seen head on) or the
// two neighbours there extended (a plane at any incidence: along a scan line the inverse
// range of a plane is a sinusoid in the angle, locally a line) predict its range within
// continuity_sigmas of the prediction's noise, and that neighbour is not itself inside a
// jump. Further passes judge again without the neighbours found mixed.
// A scan that is not on a grid (an unordered file) is left as it is, and said so.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "tlsbim/common/surface_statistics.hpp"

namespace tlsbim::reg {

struct MixedPixelConfig {
  double continuity_sigmas = 3.0;  // the tolerance in sigmas of three ranges' noise (see above)
  double min_jump_m = 0.05;        // neighbours closer in range than this are no depth edge
  double max_collisions = 0.05;    // more grid cells shared than this: not an organised scan
  int threads = 0;                 // per-point work split over this many (0 = every core); the same result for any
};

struct MixedPixels {
  std::vector<char> mixed;         // per input point
  std::size_t count = 0;
  bool organised = false;          // the points fit an angular grid
  double horizontal_step_rad = 0.0, vertical_step_rad = 0.0;
  std::string note;                // why nothing was tested, when not organised
};

// `points_scan`: one scan in its scanner frame, in the order the scanner wrote it (rows of
// the vertical sweep); `statistics` its surface statistics (noise model, approximate step).
MixedPixels find_mixed_pixels(const std::vector<Eigen::Vector3f>& points_scan, const SurfaceStatistics& statistics,
                              const MixedPixelConfig& config = {});

}  // namespace tlsbim::reg
