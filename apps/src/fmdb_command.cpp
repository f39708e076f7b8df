// tlsbim fmdb init|import|list|show|export DB [FILE]: the FM database (docs/cli/fmdb.md).
#include <cstdio>

#include "commands.hpp"
#include "tlsbim/fmdb/database.hpp"
#include "tlsbim/fmdb/exchange.hpp"
#include "tlsbim/scene/scene_mesh.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

bool has_extension(const std::string& file, const char* ext) {
  std::string e = fs::path(file).extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ext;
}

fmdb::Geometry geometry_of(const sim::FurnitureModel& m) {
  fmdb::Geometry g;
  switch (m.cls) {
    case sim::FurnitureClass::table:
      g.length = m.top.x();
      g.width = m.top.y();
      g.thickness = m.top.z();
      g.height = m.height;
      g.legs = m.legs;
      g.leg = m.leg;
      break;
    case sim::FurnitureClass::chair:
      g.pattern = m.continuous ? "continuous" : "discrete";
      if (m.continuous) {
        g.arms = m.arms;
        g.arm_length = m.arm_length;
      } else {
        g.legs = m.legs;
        g.leg = m.leg;
      }
      g.seat_length = m.seat.x();
      g.seat_width = m.seat.y();
      g.seat_height = m.seat_height;
      g.back_height = m.back_height;
      break;
    case sim::FurnitureClass::wardrobe:
      g.length = m.size.x();
      g.width = m.size.y();
      g.height = m.size.z();
      break;
    case sim::FurnitureClass::basket:
      g.section = m.round_section ? "circle" : "box";
      g.radius = m.round_section ? m.radius : 0.0;
      g.length = m.round_section ? 0.0 : m.section.x();
      g.width = m.round_section ? 0.0 : m.section.y();
      g.height = m.height;
      break;
  }
  return g;
}

void print_item(const fmdb::ItemRecord& r) {
  std::printf("%-10s %-26s %-9s %-16s %-14s %s\n", r.fm_id.c_str(), r.tag.c_str(), r.cls.c_str(), r.model.c_str(), r.room.c_str(), r.status.c_str());
}

}  // namespace

fmdb::Exchange fm_records_of(const sim::Scene& scene) {
  fmdb::Exchange ex;
  for (const auto& [name, model] : scene.catalog) {
    bool used = false;
    for (const auto& f : scene.furniture) used = used || f.model == name;
    if (!used) continue;
    ex.models.push_back({name, sim::to_string(model.cls), geometry_of(model), sim::make_furniture_mesh(model)});
  }
  for (const auto& f : scene.furniture) {
    const auto at = scene.catalog.find(f.model);
    ex.items.push_back({f.fm_id, f.tag, at != scene.catalog.end() ? sim::to_string(at->second.cls) : "", f.model, f.room, "in use"});
  }
  return ex;
}

int run_fmdb(const GlobalOptions&, const FmdbOptions& o) {
  const bool create = o.action == "init";
  auto db = fmdb::Database::open(o.db, create ? fmdb::OpenMode::create : fmdb::OpenMode::existing);
  if (!db) return fail(db.error());
  if (o.action == "init") {
    std::printf("tlsbim fmdb: %s at schema %d\n", o.db.c_str(), db->schema_version());
    return 0;
  }
  if (o.action == "import") {
    if (o.file.empty()) return fail("fmdb import: name the file to import (.csv items, .json models and items)");
    fmdb::Exchange ex;
    if (has_extension(o.file, ".csv")) {
      auto items = fmdb::read_items_csv(o.file);
      if (!items) return fail(items.error());
      ex.items = std::move(items).value();
    } else if (has_extension(o.file, ".json")) {
      auto read = fmdb::read_exchange_json(o.file);
      if (!read) return fail(read.error());
      ex = std::move(read).value();
    } else {
      return fail(o.file + ": neither .csv (items) nor .json (models and items)");
    }
    if (Status s = db->put(ex.models, ex.items); !s) return fail(s.error().message + " (nothing imported)");
    std::printf("tlsbim fmdb: imported %zu models and %zu items into %s\n", ex.models.size(), ex.items.size(), o.db.c_str());
    return 0;
  }
  if (o.action == "list") {
    auto items = db->items(o.room);
    if (!items) return fail(items.error());
    std::printf("%-10s %-26s %-9s %-16s %-14s %s\n", "FMId", "TagEPC", "Class", "Model", "Room", "Status");
    for (const auto& r : *items) print_item(r);
    std::printf("%zu items\n", items->size());
    return 0;
  }
  if (o.action == "show") {
    if (o.file.empty()) return fail("fmdb show: name the item (FM id or tag)");
    auto item = db->find_item(o.file);
    if (!item) return fail(item.error());
    if (!item->has_value()) return fail(o.db + ": no item with FM id or tag '" + o.file + "'");
    const fmdb::ItemRecord& r = **item;
    std::printf("FM id   %s\ntag     %s\nclass   %s\nmodel   %s\nroom    %s\nstatus  %s\n", r.fm_id.c_str(), r.tag.c_str(), r.cls.c_str(),
                r.model.c_str(), r.room.c_str(), r.status.c_str());
    if (!r.model.empty()) {
      auto model = db->find_model(r.model);
      if (!model) return fail(model.error());
      if (model->has_value()) {
        std::printf("mesh    %zu vertices, %zu triangles, %.3f m^2\n", (*model)->mesh.vertices.size(), (*model)->mesh.triangles.size(),
                    static_cast<double>(surface_area((*model)->mesh)));
      } else {
        std::printf("mesh    none: model '%s' is not in the database\n", r.model.c_str());
      }
    }
    return 0;
  }
  if (o.action == "export") {
    if (o.file.empty()) return fail("fmdb export: name the file to write (.csv items, .json models and items)");
    auto items = db->items();
    if (!items) return fail(items.error());
    if (has_extension(o.file, ".csv")) {
      if (Status s = fmdb::write_items_csv(o.file, *items); !s) return fail(s.error());
      std::printf("tlsbim fmdb: %zu items to %s\n", items->size(), o.file.c_str());
      return 0;
    }
    if (!has_extension(o.file, ".json")) return fail(o.file + ": neither .csv (items) nor .json (models and items)");
    auto models = db->models();
    if (!models) return fail(models.error());
    if (Status s = fmdb::write_exchange_json(o.file, {std::move(models).value(), std::move(items).value()}); !s) return fail(s.error());
    std::printf("tlsbim fmdb: models and items to %s\n", o.file.c_str());
    return 0;
  }
  return fail("fmdb: unknown action '" + o.action + "' (init, import, list, show, export)");
}

}  // namespace tlsbim::app
