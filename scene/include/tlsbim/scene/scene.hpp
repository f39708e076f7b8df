// The scene: a simulated site and its ground truth, as read from scenes/*.yaml
// (../shared/scene-format.md). Metres; angles in degrees exactly as the file gives them.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace tlsbim::sim {

// Returns from the station's own platform (the robot's deck and antenna plate under the head):
// a horizontal ring `depth` below the optical centre between two radii, fixed to the head.
// Real scans show such a ring of self-returns around the origin; it is a horizontal surface
// as dense as the floor and must never be taken for it. The defaults put it at 0.64-0.71 m
// range, elevations -51 to -60 deg.
struct SelfReturns {
  double depth = 0.55;         // m below the optical centre
  double inner_radius = 0.32;  // m, horizontal
  double outer_radius = 0.45;
};

struct ScannerModel {
  std::string profile = "default";  // the scanner profile these values started from (scanner_profile())
  double horizontal_step_deg = 0.2;
  double vertical_step_deg = 0.2;
  double vertical_fov_min_deg = -60.0;
  double vertical_fov_max_deg = 90.0;
  double height = 1.50;             // optical centre above the floor the robot stands on
  double range_noise = 0.002;       // Gaussian sigma [m] ...
  double range_noise_per_m = 0.0001;  // ... plus this much per metre of range
  double max_range = 40.0;
  bool mixed_pixels = true;
  // The head's tilt from level on its mount (an unlevelled scanner): tilt_deg about the
  // horizontal axis at tilt_azimuth_deg in the base frame. The station does not know it; the
  // compensator measures it.
  double tilt_deg = 0.0;
  double tilt_azimuth_deg = 30.0;
  std::optional<SelfReturns> self_returns;
  double wall_bow = 0.0;            // m: amplitude of a smooth bulge of wall surfaces (non-flat walls)
  double dropout_intensity = 0.0;   // returns weaker than this intensity ...
  double dropout_probability = 0.0; // ... are lost with this probability (dark materials, grazing incidence)
  // The dual-axis compensator: its reading's sigma, and its range (beyond: out of range).
  double inclinometer_sigma_deg = 0.003;
  double inclinometer_range_deg = 5.0;
};

struct OdometryDrift {
  double distance_pct = 2.0;   // translation error sigma, % of distance driven
  double yaw_deg_per_m = 1.0;  // heading error sigma per metre driven
};

struct RobotModel {
  Eigen::Vector3d start{0.0, 0.0, 0.0};  // x, y, yaw_deg
  OdometryDrift odometry_drift;
  double max_speed = 0.5;
};

struct RfidModel {
  double read_range = 6.0;
  double wall_attenuation_db = 12.0;
};

struct WallDefaults {
  double thickness = 0.15;
  double exterior_thickness = 0.30;
};

struct Room {
  std::string id;
  double floor = 0.0;
  double ceiling = 0.0;
  std::vector<Eigen::Vector2d> outline;  // interior wall faces, counter-clockwise
};

enum class OpeningType { door, window, passage };
enum class DoorState { open, closed };

struct Molding {
  double width = 0.0;
  double depth = 0.0;
  bool both_sides = false;  // sides: both
};

struct Opening {
  std::string id;
  OpeningType type = OpeningType::door;
  std::string room;
  int edge = 0;
  double offset = 0.0;  // along the edge from its start vertex to the opening's side
  double width = 0.0;
  double height = 0.0;
  double sill = 0.0;    // windows
  DoorState state = DoorState::closed;
  double leaf_angle_deg = 90.0;
  std::optional<Molding> molding;
  double recess = 0.0;  // windows: pane behind the interior face
  bool glass = true;
};

struct Column {
  enum class Shape { circle, box };
  std::string id;
  Shape shape = Shape::circle;
  Eigen::Vector2d center{0.0, 0.0};
  double radius = 0.0;                // circle
  Eigen::Vector2d size{0.0, 0.0};     // box
  double yaw_deg = 0.0;               // box
};

enum class FurnitureClass { table, chair, wardrobe, basket };

struct FurnitureModel {
  std::string name;
  FurnitureClass cls = FurnitureClass::table;
  // table
  Eigen::Vector3d top{0.0, 0.0, 0.0};  // length, width, thickness
  double height = 0.0;                 // table, basket
  int legs = 4;                        // table, discrete chair
  double leg = 0.05;                   // leg section, table and discrete chair
  // chair
  bool continuous = false;             // pattern: continuous (5-star base) vs discrete legs
  int arms = 5;
  double arm_length = 0.0;
  Eigen::Vector2d seat{0.0, 0.0};
  double seat_height = 0.0;
  double back_height = 0.0;
  // wardrobe
  Eigen::Vector3d size{0.0, 0.0, 0.0};
  // basket
  bool round_section = true;
  double radius = 0.0;
  Eigen::Vector2d section{0.0, 0.0};
};

struct FurnitureItem {
  std::string fm_id;
  std::string model;
  std::string room;
  double x = 0.0, y = 0.0, yaw_deg = 0.0;
  std::string tag;
};

struct ClutterBox {
  std::string room;
  Eigen::Vector3d center{0.0, 0.0, 0.0};
  Eigen::Vector3d size{0.0, 0.0, 0.0};
  double yaw_deg = 0.0;
};
struct Curtain {
  std::string opening;
  double cover = 0.0;
};
struct Picture {
  std::string room;
  int edge = 0;
  double offset = 0.0, width = 0.0, height = 0.0, bottom = 0.0, depth = 0.0;
};
struct Skirting {
  std::vector<std::string> rooms;  // empty = all
  double height = 0.0, depth = 0.0;
};
using Clutter = std::variant<ClutterBox, Curtain, Picture, Skirting>;

struct Facade {
  Eigen::Vector2d from{0.0, 0.0}, to{0.0, 0.0};
  double height = 0.0;
};
struct Outdoor {
  std::optional<double> ground;
  std::vector<Facade> facades;
};

struct Station {
  double x = 0.0, y = 0.0;
  std::optional<double> yaw_deg;
};

struct Scene {
  std::string name;
  std::string description;
  std::uint64_t seed = 1;
  std::string source;  // the file it was read from, for messages
  ScannerModel scanner;
  RobotModel robot;
  RfidModel rfid;
  WallDefaults walls;
  std::vector<Room> rooms;
  std::vector<Opening> openings;
  std::vector<Column> columns;
  std::map<std::string, FurnitureModel> catalog;  // built-in models plus the file's own
  std::vector<FurnitureItem> furniture;
  std::vector<Clutter> clutter;
  Outdoor outdoor;
  std::vector<Station> stations;

  const Room* find_room(const std::string& id) const;
  const Opening* find_opening(const std::string& id) const;
  // Index of the room whose outline contains (x, y), or -1.
  int room_at(double x, double y) const;
};

// The catalog every scene starts from (scene-format.md's example models).
std::map<std::string, FurnitureModel> builtin_catalog();

const char* to_string(FurnitureClass c);
const char* to_string(OpeningType t);

}  // namespace tlsbim::sim
