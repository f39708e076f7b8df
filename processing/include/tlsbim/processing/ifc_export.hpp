// model.ifc: the building model as IFC4 (ISO 16739-1:2018, STEP physical file ISO 10303-21),
// seed 003's IFC-ready output. docs/ifc.md says what each element becomes and why we write
// STEP ourselves instead of through IFC++.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/mesh.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::proc {

// One placed piece of furniture with the mesh of its FM model (item frame, metres).
struct IfcFurnitureItem {
  std::string fm_id, tag, cls, model, room;
  Eigen::Isometry3d T_world_item = Eigen::Isometry3d::Identity();
  TriangleMesh mesh;
  double d_cm = 0.0, p_pct = 0.0, score = 0.0;  // the fit scores (docs/furniture.md)
};

struct IfcExportConfig {
  std::string project = "tlsbim survey";
  std::string site = "site";
  std::string timestamp = "1970-01-01T00:00:00";  // FILE_NAME's time stamp (ISO 8601)
  // A wall seen from one side only has no measured thickness: it gets this one, behind its face.
  double single_sided_wall_thickness = 0.10;
  double slab_thickness = 0.20;      // floor slabs below the floor, ceiling slabs above the ceiling
  double opening_clearance = 0.01;   // an opening's void reaches this far past both wall faces
};

struct IfcExport {
  std::string step;                        // the whole file
  std::map<std::string, int> products;     // IfcWall, IfcDoor, ... -> how many were written
  std::vector<std::string> warnings;       // what was left out or given a default, and why
};

// The IfcProject -> IfcSite -> IfcBuilding -> IfcBuildingStorey -> IfcSpace tree, one IfcWall
// per physical wall (the faces a volumetric wall joins are one wall), openings voiding their
// wall and filled by an IfcDoor or IfcWindow, slabs, columns, furniture with a property set.
// GlobalIds derive from the elements' ids, so the same model gives the same ids.
Result<IfcExport> to_ifc(const BuildingModel& model, const std::vector<IfcFurnitureItem>& furniture,
                         const IfcExportConfig& config = {});
Result<IfcExport> write_ifc(const std::filesystem::path& path, const BuildingModel& model,
                            const std::vector<IfcFurnitureItem>& furniture, const IfcExportConfig& config = {});

// The 22-character IFC GlobalId (base-64 alphabet 0-9A-Za-z_$) of a 128-bit value derived from `key`.
std::string ifc_global_id(const std::string& key);
// A STEP string literal body for UTF-8 text: ' and \ doubled, non-ASCII as \X2\...\X0\ (UTF-16)
// or \X4\...\X0\; invalid UTF-8 bytes become U+FFFD.
std::string step_string(const std::string& utf8);

// How the writer groups wall faces into physical walls: faces joined by volumetric walls are one
// wall. `faces` index BuildingModel::walls; `thickness` is measured or the single-sided default.
struct PhysicalWall {
  std::string id;              // the first face's id
  std::vector<int> faces;
  int reference = 0;           // the face whose plane is the wall's room-side face
  double thickness = 0.0;
  bool measured = false;       // thickness from a volumetric wall
  double s0 = 0.0, s1 = 0.0;   // extent along the reference face's direction from its start
  double z0 = 0.0, z1 = 0.0;
};
std::vector<PhysicalWall> physical_walls(const BuildingModel& model, const IfcExportConfig& config = {});

}  // namespace tlsbim::proc
