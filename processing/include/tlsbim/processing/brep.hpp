// B-Rep of a room from its plane equations: walls in loop order, floor, ceiling and columns
// extruded floor to ceiling as through-holes. And the topology check the tests run.
#pragma once

#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {

// Vertices from plane intersections (wall i with wall i+1, with floor and ceiling).
Result<BRep> build_room_brep(const Room& room, const std::vector<Wall>& walls, const std::vector<Column>& columns);

struct TopologyReport {
  bool closed = false;          // every edge bounds exactly two faces, used once in each direction
  bool loops_closed = false;    // every loop is a closed chain of edges
  int vertices = 0, edges = 0, faces = 0, loops = 0, shells = 1, genus = 0;
  int euler_poincare = 0;       // V - E + F - (L - F) - 2 (S - G), zero for a valid solid
  std::vector<std::string> problems;
  bool ok() const { return closed && loops_closed && euler_poincare == 0 && problems.empty(); }
};

// `genus`: through-holes the solid must have (one per floor-to-ceiling column).
TopologyReport check_topology(const BRep& brep, int genus);

}  // namespace tlsbim::proc
