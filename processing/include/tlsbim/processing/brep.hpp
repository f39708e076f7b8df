// B-Rep of a room from its plane equations: walls in loop order, floor, ceiling and columns
// extruded floor to ceiling as through-holes. And the topology check the tests run.
#pragma once

#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {

// An opening cut into one of the room's wall faces (wall coordinates: u along the wall from its
// start, v up from the room's floor at the wall's middle). The room's shell stays closed: the
// opening is a pocket `depth` deep behind the face, bounded by its reveals (jambs, head, sill)
// and its pane; a door's pocket reaches the floor, so the wall's outer loop goes round it and
// its threshold joins the floor. Windows are inner loops of the wall's face.
struct BRepOpening {
  std::size_t wall_slot = 0;  // index into Room::walls
  std::string element;        // the opening's id
  double u0 = 0.0, u1 = 0.0, v0 = 0.0, v1 = 0.0;
  double depth = 0.10;
  bool reaches_floor = false;
};

// Vertices from plane intersections (wall i with wall i+1, with floor and ceiling; an
// opening's corners with its jamb, head and sill planes). Openings of one wall must not
// overlap and must lie inside the face.
Result<BRep> build_room_brep(const Room& room, const std::vector<Wall>& walls, const std::vector<Column>& columns,
                             const std::vector<BRepOpening>& openings = {});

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
