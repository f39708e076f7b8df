// The building model (DESIGN.md, "Building model"): levels -> rooms -> B-Rep, walls,
// columns and volumetric walls between rooms. Metres, world frame, z up.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace tlsbim::proc {

// Boundary representation of one room's volume (Mortenson): planar surfaces, faces bounded
// by loops of oriented edges, edges between two faces, vertices.
struct BRep {
  enum class FaceKind { floor, ceiling, wall, column, opening };  // opening: a reveal or the pane of a wall opening
  struct Edge {
    int v0 = -1, v1 = -1;
    int face_a = -1, face_b = -1;  // the two faces the edge bounds
  };
  struct EdgeUse {
    int edge = -1;
    bool forward = true;  // traversed v0 -> v1
  };
  struct Face {
    FaceKind kind = FaceKind::wall;
    std::string element;  // id of the wall/column it belongs to, or the room's floor/ceiling
    Eigen::Vector4d plane{0, 0, 1, 0};  // n.x + d = 0, n pointing out of the room's volume
    std::vector<std::vector<EdgeUse>> loops;  // loops[0] outer, others inner (holes)
  };
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Edge> edges;
  std::vector<Face> faces;
};

struct Wall {
  std::string id;    // "<room>/w<i>", in loop order around the room
  std::string room;
  Eigen::Vector4d plane{1, 0, 0, 0};       // n.x + d = 0, unit n horizontal, into the room
  Eigen::Vector2d start{0, 0}, end{0, 0};  // floor-plan corners, counter-clockwise around the room
  double width = 0.0;                      // |end - start|
  double height = 0.0;                     // ceiling - floor at the wall's middle
  std::size_t inliers = 0;                 // points matched to the plane
  double delta = 0.0;                      // mean point-to-plane distance of those points
  double rms = 0.0;
  std::string previous, next;              // the walls it meets at its start and end
  // False: no surface backs the line (no planar patch near it, or none along it), so the outline is closed there
  // where the data ends (a scan that stopped, a room seen through a door). An unobserved
  // boundary, not a wall: no metrics, openings, thickness or IfcWall (an IfcVirtualElement).
  bool observed = true;
};

struct Column {
  enum class Shape { circle, box };
  std::string id;
  std::string room;
  Shape shape = Shape::circle;
  Eigen::Vector2d center{0, 0};
  double radius = 0.0;              // circle
  Eigen::Vector2d size{0, 0};       // box, along its own axes
  double yaw = 0.0;                 // box, radians
  double z0 = 0.0, z1 = 0.0;
  double fit_rms = 0.0;             // of the cross-section fit
  std::size_t points = 0;
};

// Two faces of neighbouring rooms seen from both sides: one wall with a measured thickness.
struct VolumetricWall {
  std::string id;
  std::string face_a, face_b;  // wall ids
  double thickness = 0.0;
  double overlap = 0.0;        // length along which the faces face each other
};

// A door, window or passage through a wall (scene-format.md's types), in wall coordinates:
// u along the wall from its start corner, v up from the room's floor.
struct Opening {
  enum class Type { door, window, passage };
  enum class State { none, open, closed };  // doors only
  enum class Side { none, molding, recess };  // what the profile across an edge showed (Fig. 9, 10)
  std::string id;
  std::string wall;                 // the face it was found on
  std::vector<std::string> faces;   // every wall face it was found on (both sides of a volumetric wall)
  Type type = Type::window;
  State state = State::none;
  double u0 = 0.0, u1 = 0.0, v0 = 0.0, v1 = 0.0;
  Side left = Side::none, right = Side::none, bottom = Side::none, top = Side::none;
  bool molding = false;             // a molding frames it (at least two sides)
  double leaf_depth = 0.0;          // closed doors: the leaf's distance behind the wall's face
  double edge_scatter = 0.0;        // of its sides' slice-by-slice positions (1.4826 MAD), m
  double empty_share = 0.0;         // of its cells: rays passed through ...
  double occluded_share = 0.0;      // ... or something stood in front
  std::vector<std::string> rooms;   // the rooms it connects (doors, passages)
  std::vector<std::string> constraints;  // regularisation constraints applied
  double width() const { return u1 - u0; }
  double height() const { return v1 - v0; }
};

struct Room {
  std::string id;
  Eigen::Vector4d floor_plane{0, 0, 1, 0};    // normal up
  Eigen::Vector4d ceiling_plane{0, 0, -1, 0}; // normal down
  double floor_z = 0.0, ceiling_z = 0.0;      // at the room's centroid
  std::vector<Eigen::Vector2d> outline;       // wall corners, counter-clockwise
  std::vector<int> walls;                     // indices into BuildingModel::walls, loop order
  std::vector<int> columns;
  std::vector<int> stations;                  // scan stations standing in the room
  double area = 0.0;
  BRep brep;
};

struct BuildingModel {
  std::vector<Room> rooms;  // one level for now
  std::vector<Wall> walls;
  std::vector<Column> columns;
  std::vector<VolumetricWall> volumetric_walls;
  std::vector<Opening> openings;
  std::vector<std::pair<std::string, std::string>> room_links;  // rooms connected by a door or passage
  std::vector<std::string> notes;  // what could not be found, and why
  double voxel_size = 0.0;         // epsilon of the floor/ceiling voxel space
  double noise_sigma = 0.0;        // range noise estimated from the floor slab
  double point_spacing_p90 = 0.0;  // the sparse end of the point spacing on the surfaces
  std::string scale;               // what the cloud measured and the sizes derived from it (StructureScale)
};

// The height of a (non-vertical) plane n.x + d = 0 above the point xy: floors and ceilings.
double z_on(const Eigen::Vector4d& plane, const Eigen::Vector2d& xy);
// Whether xy lies inside a simple polygon (a room's outline; even-odd rule).
bool inside_outline(const std::vector<Eigen::Vector2d>& outline, const Eigen::Vector2d& xy);

const char* to_string(BRep::FaceKind kind);
const char* to_string(Opening::Type type);
const char* to_string(Opening::State state);
const char* to_string(Opening::Side side);

}  // namespace tlsbim::proc

namespace tlsbim::proc {

// The model expressed in another frame: T_target_model applied to every plane, point and
// vertex (evaluation uses it to lay a model beside ground truth given in another frame).
BuildingModel transformed(const BuildingModel& model, const Eigen::Isometry3d& T_target_model);

}  // namespace tlsbim::proc
