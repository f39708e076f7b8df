// The IFC tests' two independent readers: web-ifc (npm registry, under node; tools/web_ifc_read.cjs)
// and IFC++ (Debian's libifcplusplus; tools/ifcpp_read.cpp), and the checks every exported model
// gets: both load it without a problem, the entity counts are the model's, every product has
// geometry, wall/slab/space/column volumes are within 1 % of the model's, openings lie in their wall.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tlsbim/processing/ifc_export.hpp"

namespace tlsbim::test {

struct IfcProductRead {
  std::string type, global_id, name;
  int triangles = 0;
  double volume = 0.0;
  Eigen::Vector3d min{0, 0, 0}, max{0, 0, 0};  // web-ifc's frame: y up (x, z, -y of ours)
};

struct WebIfcRead {
  int exit_code = -1;
  std::string schema, stderr_text;
  std::map<std::string, int> counts;  // IFCWALL -> n
  std::vector<IfcProductRead> products;
  std::vector<std::string> messages;  // what web-ifc logged
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline WebIfcRead read_with_web_ifc(const std::filesystem::path& file) {
  WebIfcRead out;
  EXPECT_EQ(std::system((std::string(TLSBIM_NODE) + " --version > /dev/null 2>&1").c_str()), 0) << "node (" << TLSBIM_NODE << ") is missing: run scripts/setup.sh";
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(TLSBIM_WEB_IFC) / "web-ifc-api-node.js")) << "web-ifc is missing at " << TLSBIM_WEB_IFC << ": run scripts/setup.sh";
  const std::filesystem::path json_file = file.string() + ".web-ifc.json", err_file = file.string() + ".web-ifc.err";
  const std::string command = std::string(TLSBIM_NODE) + " --no-warnings " + TLSBIM_TEST_TOOLS + "/web_ifc_read.cjs " + TLSBIM_WEB_IFC + " " +
                              file.string() + " > " + json_file.string() + " 2> " + err_file.string();
  out.exit_code = std::system(command.c_str());
  out.stderr_text = slurp(err_file);
  if (out.exit_code != 0) return out;
  const auto doc = nlohmann::json::parse(slurp(json_file), nullptr, false);
  if (doc.is_discarded()) {
    out.exit_code = -2;
    return out;
  }
  out.schema = doc.value("schema", "");
  for (const auto& [k, v] : doc["counts"].items()) out.counts[k] = v.get<int>();
  for (const auto& m : doc["messages"]) out.messages.push_back(m.get<std::string>());
  for (const auto& p : doc["products"]) {
    IfcProductRead r;
    r.type = p["type"].get<std::string>();
    r.global_id = p["global_id"].get<std::string>();
    r.name = p["name"].get<std::string>();
    r.triangles = p["triangles"].get<int>();
    r.volume = p["volume"].get<double>();
    if (r.triangles > 0) {
      for (int d = 0; d < 3; ++d) r.min[d] = p["min"][static_cast<std::size_t>(d)].get<double>(), r.max[d] = p["max"][static_cast<std::size_t>(d)].get<double>();
    }
    out.products.push_back(r);
  }
  return out;
}

struct IfcppRead {
  int exit_code = -1;
  int problems = -1;
  std::map<std::string, int> counts;  // IfcWall -> n
  std::string output;
};

inline IfcppRead read_with_ifcpp(const std::filesystem::path& file) {
  IfcppRead out;
  const std::filesystem::path text = file.string() + ".ifcpp.txt";
  out.exit_code = std::system((std::string(TLSBIM_IFCPP_READ) + " " + file.string() + " > " + text.string() + " 2>&1").c_str());
  out.output = slurp(text);
  std::istringstream in(out.output);
  for (std::string line; std::getline(in, line);) {
    std::istringstream s(line);
    std::string word, name;
    int n = 0;
    s >> word;
    if (word == "count" && (s >> name >> n)) out.counts[name] = n;
    if (word == "problems") s >> out.problems;
  }
  return out;
}

// What the model says the IFC must hold.
struct ExpectedIfc {
  std::map<std::string, int> counts;          // IfcWall -> n (web-ifc's upper-case names are compared too)
  std::map<std::string, double> volumes;      // product name -> m^3
  std::map<std::string, std::string> opening_wall;  // opening name -> its wall's name
  std::map<std::string, int> triangles;       // furniture name -> its mesh's triangles
  std::set<std::string> circular;             // circular columns: readers tessellate them
};

inline double outline_area(const std::vector<Eigen::Vector2d>& o) {
  double a = 0.0;
  for (std::size_t i = 0; i < o.size(); ++i) a += o[i].x() * o[(i + 1) % o.size()].y() - o[(i + 1) % o.size()].x() * o[i].y();
  return 0.5 * std::abs(a);
}

// Volumes from the model's own numbers: a wall is its faces' span x thickness x height less
// its openings' width x height x thickness; slabs are outline area x slab thickness.
inline ExpectedIfc expected_ifc(const proc::BuildingModel& m, const std::vector<proc::IfcFurnitureItem>& furniture,
                                const proc::IfcExportConfig& config = {}) {
  ExpectedIfc e;
  const auto walls = proc::physical_walls(m, config);
  std::map<std::string, const proc::PhysicalWall*> wall_of_face;
  for (const auto& w : walls) {
    for (const int f : w.faces) wall_of_face[m.walls[static_cast<std::size_t>(f)].id] = &w;
    e.volumes[w.id] = (w.s1 - w.s0) * w.thickness * (w.z1 - w.z0);
  }
  int doors = 0, windows = 0;
  for (const auto& o : m.openings) {
    const proc::PhysicalWall* w = wall_of_face.at(o.wall);
    e.volumes[w->id] -= o.width() * o.height() * w->thickness;
    e.opening_wall[o.id] = w->id;
    doors += o.type == proc::Opening::Type::door;
    windows += o.type == proc::Opening::Type::window;
  }
  int ceilings = 0, spaces = 0;
  for (const auto& r : m.rooms) {
    const double area = outline_area(r.outline);
    // A room without a polygon outline (no walls found around it) is left out with a warning.
    if (r.outline.size() < 3 || !(area > 1e-6) || !std::isfinite(r.floor_z)) continue;
    ++spaces;
    e.volumes[r.id + " floor"] = area * config.slab_thickness;
    if (r.ceiling_z > r.floor_z) {
      ++ceilings;
      e.volumes[r.id + " ceiling"] = area * config.slab_thickness;
      e.volumes[r.id] = area * (r.ceiling_z - r.floor_z);
    }
  }
  for (const auto& c : m.columns) {
    if (c.shape == proc::Column::Shape::circle) e.circular.insert(c.id);
    e.volumes[c.id] = (c.shape == proc::Column::Shape::circle ? M_PI * c.radius * c.radius : c.size.x() * c.size.y()) * (c.z1 - c.z0);
  }
  for (const auto& f : furniture) e.triangles[f.fm_id] = static_cast<int>(f.mesh.triangle_count());
  const auto unobserved = std::count_if(m.walls.begin(), m.walls.end(), [](const proc::Wall& w) { return !w.observed; });
  e.counts = {{"IfcWall", static_cast<int>(walls.size())}, {"IfcVirtualElement", static_cast<int>(unobserved)}, {"IfcOpeningElement", static_cast<int>(m.openings.size())}, {"IfcDoor", doors},
              {"IfcWindow", windows}, {"IfcSpace", spaces}, {"IfcSlab", spaces + ceilings},
              {"IfcColumn", static_cast<int>(m.columns.size())}, {"IfcFurniture", static_cast<int>(furniture.size())}};
  return e;
}

inline std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// Writes `file` from the model and checks it through both readers against the model.
inline void expect_ifc_read_back(const proc::BuildingModel& m, const std::vector<proc::IfcFurnitureItem>& furniture,
                                 const std::filesystem::path& file, const proc::IfcExportConfig& config = {}) {
  auto written = proc::write_ifc(file, m, furniture, config);
  ASSERT_TRUE(written.ok()) << written.error().message;
  const ExpectedIfc e = expected_ifc(m, furniture, config);
  for (const auto& [type, n] : e.counts) EXPECT_EQ(written->products.at(type), n) << type << " written";

  const IfcppRead ifcpp = read_with_ifcpp(file);
  EXPECT_EQ(ifcpp.exit_code, 0) << ifcpp.output.substr(0, 2000);
  EXPECT_EQ(ifcpp.problems, 0) << ifcpp.output.substr(0, 2000);
  for (const auto& [type, n] : e.counts) EXPECT_EQ(ifcpp.counts.count(type) ? ifcpp.counts.at(type) : 0, n) << type << " by IFC++";

  const WebIfcRead web = read_with_web_ifc(file);
  ASSERT_EQ(web.exit_code, 0) << web.stderr_text;
  EXPECT_EQ(web.schema, "IFC4");
  EXPECT_TRUE(web.messages.empty()) << web.messages.front();
  for (const auto& [type, n] : e.counts) EXPECT_EQ(web.counts.count(upper(type)) ? web.counts.at(upper(type)) : 0, n) << type << " by web-ifc";
  std::map<std::string, const IfcProductRead*> by_name;
  std::size_t volumes_checked = 0;
  double worst = 0.0;
  for (const auto& p : web.products) {
    by_name[p.type + ":" + p.name] = &p;
    EXPECT_EQ(p.global_id.size(), 22u) << p.name;
    const bool space_without_volume = p.type == "IFCSPACE" && !e.volumes.count(p.name);
    if (!space_without_volume) {
      EXPECT_GT(p.triangles, 0) << p.type << " " << p.name << " has no geometry in web-ifc";
    }
    if (p.type == "IFCWALL" || p.type == "IFCSLAB" || p.type == "IFCSPACE" || p.type == "IFCCOLUMN") {
      if (space_without_volume) continue;
      ASSERT_TRUE(e.volumes.count(p.name)) << p.type << " " << p.name << " is not in the model";
      const double want = e.volumes.at(p.name);
      if (e.circular.count(p.name)) {
        // The file holds an exact circle (IfcCircleProfileDef); web-ifc 0.0.81 tessellates it with
        // 11 segments (94.6 % of the area): between the inscribed 10-gon and the circle.
        EXPECT_LE(p.volume, want * 1.001) << p.name;
        EXPECT_GE(p.volume, want * 0.999 * 10.0 / (2.0 * M_PI) * std::sin(2.0 * M_PI / 10.0)) << p.name;
        continue;
      }
      const double relative = std::abs(p.volume - want) / want;
      EXPECT_LE(relative, 0.01) << p.type << " " << p.name << ": web-ifc volume " << p.volume << " m^3, the model's " << want;
      worst = std::max(worst, relative);
      ++volumes_checked;
    }
    if (p.type == "IFCFURNITURE") {
      EXPECT_EQ(p.triangles, e.triangles.at(p.name)) << p.name;
    }
  }
  if (!e.volumes.empty()) {
    EXPECT_GT(volumes_checked, 0u);
  }
  for (const auto& [opening, wall] : e.opening_wall) {
    const auto o = by_name.find("IFCOPENINGELEMENT:" + opening);
    const auto w = by_name.find("IFCWALL:" + wall);
    ASSERT_TRUE(o != by_name.end() && w != by_name.end()) << opening << " in " << wall;
    const double slack = config.opening_clearance + 1e-3;
    for (int d = 0; d < 3; ++d) {
      EXPECT_GE(o->second->min[d], w->second->min[d] - slack) << opening << " leaves its wall " << wall << " (axis " << d << ")";
      EXPECT_LE(o->second->max[d], w->second->max[d] + slack) << opening << " leaves its wall " << wall << " (axis " << d << ")";
    }
  }
  std::printf("IFC %s: %zu bytes; IFC++ %d problems; web-ifc %zu messages, %zu products, %zu volumes within %.3f %%\n", file.filename().c_str(),
              written->step.size(), ifcpp.problems, web.messages.size(), web.products.size(), volumes_checked, 100.0 * worst);
}

}  // namespace tlsbim::test
