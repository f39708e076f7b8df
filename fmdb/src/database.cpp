#include "tlsbim/fmdb/database.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "geometry_json.hpp"

namespace tlsbim::fmdb {
namespace {

// Schema migrations: step k takes a file from user_version k to k + 1.
const char* const kMigrations[] = {
    // 0 -> 1
    "CREATE TABLE models ("
    "  name TEXT PRIMARY KEY,"
    "  class TEXT NOT NULL,"
    "  geometry TEXT NOT NULL,"  // JSON: the discriminatory geometry (records.hpp Geometry)
    "  mesh BLOB NOT NULL);"     // item-frame triangle mesh, mesh_blob() layout
    "CREATE TABLE items ("
    "  fm_id TEXT PRIMARY KEY,"
    "  tag TEXT UNIQUE,"
    "  class TEXT NOT NULL,"
    "  model TEXT REFERENCES models(name),"
    "  room TEXT NOT NULL DEFAULT '',"
    "  status TEXT NOT NULL DEFAULT 'in use');"
    "CREATE TABLE runs ("
    "  id INTEGER PRIMARY KEY AUTOINCREMENT,"
    "  started TEXT NOT NULL,"
    "  site TEXT NOT NULL,"
    "  session TEXT NOT NULL);"
    "CREATE TABLE sightings ("
    "  run INTEGER NOT NULL REFERENCES runs(id),"
    "  fm_id TEXT NOT NULL REFERENCES items(fm_id),"
    "  room TEXT NOT NULL,"
    "  pose TEXT NOT NULL,"  // JSON: T_world_item, row-major 4 x 4
    "  d_cm REAL, p_pct REAL, score REAL,"
    "  time TEXT NOT NULL,"
    "  PRIMARY KEY (run, fm_id));",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == kSchemaVersion);

// Binary layout of a mesh: u32 vertices, u32 triangles, vertices x 3 f32, triangles x 3 u32,
// triangles x u8 materials; little-endian (the machines we run on).
std::string mesh_blob(const TriangleMesh& m) {
  std::string out;
  const auto put = [&out](const void* p, std::size_t n) { out.append(static_cast<const char*>(p), n); };
  const auto nv = static_cast<std::uint32_t>(m.vertices.size()), nt = static_cast<std::uint32_t>(m.triangles.size());
  put(&nv, 4);
  put(&nt, 4);
  for (const auto& v : m.vertices) put(v.data(), 12);
  for (const auto& t : m.triangles) {
    const std::uint32_t idx[3] = {static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]), static_cast<std::uint32_t>(t[2])};
    put(idx, 12);
  }
  put(m.materials.data(), m.materials.size());
  return out;
}

Result<TriangleMesh> mesh_from_blob(const void* data, std::size_t size, const std::string& who) {
  const auto* p = static_cast<const unsigned char*>(data);
  const auto bad = [&](const std::string& why) { return make_error(Errc::invalid_data, who + ": mesh " + why); };
  if (size < 8) return bad("is " + std::to_string(size) + " bytes, shorter than its header");
  std::uint32_t nv = 0, nt = 0;
  std::memcpy(&nv, p, 4);
  std::memcpy(&nt, p + 4, 4);
  const std::size_t need = 8 + 12 * static_cast<std::size_t>(nv) + 13 * static_cast<std::size_t>(nt);
  if (size != need) return bad("of " + std::to_string(nv) + " vertices and " + std::to_string(nt) + " triangles needs " + std::to_string(need) + " bytes, has " + std::to_string(size));
  TriangleMesh m;
  m.vertices.resize(nv);
  m.triangles.resize(nt);
  m.materials.resize(nt);
  std::size_t at = 8;
  for (auto& v : m.vertices) {
    std::memcpy(v.data(), p + at, 12);
    at += 12;
    if (!v.allFinite()) return bad("has a vertex that is not a number");
  }
  for (auto& t : m.triangles) {
    std::uint32_t idx[3];
    std::memcpy(idx, p + at, 12);
    at += 12;
    for (int k = 0; k < 3; ++k) {
      if (idx[k] >= nv) return bad("has a triangle naming vertex " + std::to_string(idx[k]) + " of " + std::to_string(nv));
      t[k] = static_cast<int>(idx[k]);
    }
  }
  std::memcpy(m.materials.data(), p + at, nt);
  return m;
}

std::string text_of(sqlite3_stmt* s, int col) {
  const unsigned char* t = sqlite3_column_text(s, col);
  return t == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(t));
}

}  // namespace

struct Database::Impl {
  sqlite3* db = nullptr;
  std::filesystem::path path;
  int version = 0;

  ~Impl() {
    if (db != nullptr) sqlite3_close(db);
  }
  Error error(const std::string& what) const {
    return make_error(Errc::io_error, path.string() + ": " + what + ": " + (db != nullptr ? sqlite3_errmsg(db) : "no database"));
  }
  Status exec(const std::string& sql, const std::string& what) {
    char* message = nullptr;
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string m = message != nullptr ? message : sqlite3_errmsg(db);
      sqlite3_free(message);
      return make_error(Errc::io_error, path.string() + ": " + what + ": " + m);
    }
    return {};
  }

  // A prepared statement, finalised when it goes out of scope.
  struct Statement {
    sqlite3_stmt* s = nullptr;
    ~Statement() { sqlite3_finalize(s); }
  };
  Result<std::unique_ptr<Statement>> prepare(const char* sql) const {
    auto st = std::make_unique<Statement>();
    if (sqlite3_prepare_v2(db, sql, -1, &st->s, nullptr) != SQLITE_OK) return error("cannot prepare a query");
    return st;
  }

  // Runs `body` in one transaction: committed when it succeeds, rolled back otherwise.
  template <class F>
  Status transaction(const std::string& what, F&& body) {
    if (Status s = exec("BEGIN IMMEDIATE", what); !s) return s;
    Status result = body();
    if (!result) {
      (void)exec("ROLLBACK", what);
      return result;
    }
    if (Status s = exec("COMMIT", what); !s) {
      (void)exec("ROLLBACK", what);
      return s;
    }
    return {};
  }

  Result<std::vector<ItemRecord>> select_items(const char* sql, const std::string& arg) const {
    auto st = prepare(sql);
    if (!st) return std::move(st).error();
    if (!arg.empty()) sqlite3_bind_text((*st)->s, 1, arg.c_str(), -1, SQLITE_TRANSIENT);
    std::vector<ItemRecord> out;
    int rc = SQLITE_ROW;
    while ((rc = sqlite3_step((*st)->s)) == SQLITE_ROW) {
      ItemRecord r;
      r.fm_id = text_of((*st)->s, 0);
      r.tag = text_of((*st)->s, 1);
      r.cls = text_of((*st)->s, 2);
      r.model = text_of((*st)->s, 3);
      r.room = text_of((*st)->s, 4);
      r.status = text_of((*st)->s, 5);
      out.push_back(std::move(r));
    }
    if (rc != SQLITE_DONE) return error("cannot read the items");
    return out;
  }

  Result<std::vector<ModelRecord>> select_models(const char* sql, const std::string& arg) const {
    auto st = prepare(sql);
    if (!st) return std::move(st).error();
    if (!arg.empty()) sqlite3_bind_text((*st)->s, 1, arg.c_str(), -1, SQLITE_TRANSIENT);
    std::vector<ModelRecord> out;
    int rc = SQLITE_ROW;
    while ((rc = sqlite3_step((*st)->s)) == SQLITE_ROW) {
      ModelRecord m;
      m.name = text_of((*st)->s, 0);
      m.cls = text_of((*st)->s, 1);
      const std::string who = path.string() + ": model '" + m.name + "'";
      auto geometry = geometry_from_json(nlohmann::json::parse(text_of((*st)->s, 2), nullptr, false), who);
      if (!geometry) return std::move(geometry).error();
      m.geometry = *geometry;
      auto mesh = mesh_from_blob(sqlite3_column_blob((*st)->s, 3), static_cast<std::size_t>(sqlite3_column_bytes((*st)->s, 3)), who);
      if (!mesh) return std::move(mesh).error();
      m.mesh = std::move(mesh).value();
      out.push_back(std::move(m));
    }
    if (rc != SQLITE_DONE) return error("cannot read the models");
    return out;
  }
};

Database::Database(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Database::Database(Database&&) noexcept = default;
Database& Database::operator=(Database&&) noexcept = default;
Database::~Database() = default;

const std::filesystem::path& Database::path() const { return impl_->path; }
int Database::schema_version() const { return impl_->version; }

Result<Database> Database::open(const std::filesystem::path& path, OpenMode mode) {
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (!exists && mode == OpenMode::existing) {
    return make_error(Errc::not_found, path.string() + ": no FM database there (`tlsbim fmdb init` makes one)");
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  const int flags = SQLITE_OPEN_READWRITE | (mode == OpenMode::create ? SQLITE_OPEN_CREATE : 0);
  if (sqlite3_open_v2(path.string().c_str(), &impl->db, flags, nullptr) != SQLITE_OK) return impl->error("cannot open");
  sqlite3_busy_timeout(impl->db, 5000);  // another process writing: wait for it, then fail
  if (Status s = impl->exec("PRAGMA foreign_keys = ON", "cannot enable foreign keys"); !s) return s.error();
  // Not a database at all (a text file named .fmdb): the first read says so.
  auto st = impl->prepare("PRAGMA user_version");
  if (!st) return make_error(Errc::invalid_data, path.string() + ": not an SQLite database (" + st.error().message + ")");
  if (sqlite3_step((*st)->s) != SQLITE_ROW) return make_error(Errc::invalid_data, path.string() + ": not an SQLite database");
  impl->version = sqlite3_column_int((*st)->s, 0);
  st.value().reset();
  if (impl->version > kSchemaVersion) {
    return make_error(Errc::invalid_data, path.string() + ": schema version " + std::to_string(impl->version) +
                                              " is newer than this tlsbim reads (" + std::to_string(kSchemaVersion) +
                                              "); update tlsbim, the file is left as it is");
  }
  if (impl->version < kSchemaVersion) {
    Impl& db = *impl;
    const Status migrated = db.transaction("cannot migrate the schema", [&]() -> Status {
      for (int v = db.version; v < kSchemaVersion; ++v) {
        if (Status s = db.exec(kMigrations[v], "migration " + std::to_string(v) + " -> " + std::to_string(v + 1)); !s) return s;
      }
      return db.exec("PRAGMA user_version = " + std::to_string(kSchemaVersion), "cannot set the schema version");
    });
    if (!migrated) return migrated.error();
    impl->version = kSchemaVersion;
  }
  return Database(std::move(impl));
}

Status Database::put(const std::vector<ModelRecord>& models, const std::vector<ItemRecord>& items) {
  const auto& classes = furniture_classes();
  std::set<std::string> model_names;
  for (const ModelRecord& m : models) {
    if (m.name.empty()) return make_error(Errc::invalid_argument, impl_->path.string() + ": a model without a name");
    if (std::find(classes.begin(), classes.end(), m.cls) == classes.end()) {
      return make_error(Errc::invalid_argument, impl_->path.string() + ": model '" + m.name + "': unknown class '" + m.cls + "' (table, chair, wardrobe, basket)");
    }
    if (m.mesh.empty()) return make_error(Errc::invalid_argument, impl_->path.string() + ": model '" + m.name + "' has no mesh");
    model_names.insert(m.name);
  }
  std::map<std::string, std::string> tag_owner;
  for (const ItemRecord& it : items) {
    const std::string who = impl_->path.string() + ": item '" + it.fm_id + "'";
    if (it.fm_id.empty()) return make_error(Errc::invalid_argument, impl_->path.string() + ": an item without an FM id");
    if (std::find(classes.begin(), classes.end(), it.cls) == classes.end()) {
      return make_error(Errc::invalid_argument, who + ": unknown class '" + it.cls + "' (table, chair, wardrobe, basket)");
    }
    if (!it.tag.empty()) {
      auto [at, fresh] = tag_owner.emplace(it.tag, it.fm_id);
      if (!fresh && at->second != it.fm_id) {
        return make_error(Errc::invalid_argument, who + ": tag " + it.tag + " is already item '" + at->second + "''s; one tag per item");
      }
    }
  }
  return impl_->transaction("cannot write the records", [&]() -> Status {
    // Upserts: a record already there is updated in place (INSERT OR REPLACE would delete the
    // row a new one clashes with, e.g. the item that holds a tag already).
    auto put_model = impl_->prepare(
        "INSERT INTO models (name, class, geometry, mesh) VALUES (?1, ?2, ?3, ?4) "
        "ON CONFLICT(name) DO UPDATE SET class = excluded.class, geometry = excluded.geometry, mesh = excluded.mesh");
    if (!put_model) return put_model.error();
    for (const ModelRecord& m : models) {
      sqlite3_stmt* s = (*put_model)->s;
      sqlite3_reset(s);
      const std::string geometry = geometry_to_json(m.geometry).dump();
      const std::string blob = mesh_blob(m.mesh);
      sqlite3_bind_text(s, 1, m.name.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 2, m.cls.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 3, geometry.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_blob(s, 4, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
      if (sqlite3_step(s) != SQLITE_DONE) return impl_->error("model '" + m.name + "' not written");
    }
    auto put_item = impl_->prepare(
        "INSERT INTO items (fm_id, tag, class, model, room, status) VALUES (?1, ?2, ?3, ?4, ?5, ?6) "
        "ON CONFLICT(fm_id) DO UPDATE SET tag = excluded.tag, class = excluded.class, model = excluded.model, room = excluded.room, "
        "status = excluded.status");
    if (!put_item) return put_item.error();
    for (const ItemRecord& it : items) {
      sqlite3_stmt* s = (*put_item)->s;
      sqlite3_reset(s);
      sqlite3_bind_text(s, 1, it.fm_id.c_str(), -1, SQLITE_TRANSIENT);
      if (it.tag.empty()) sqlite3_bind_null(s, 2); else sqlite3_bind_text(s, 2, it.tag.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 3, it.cls.c_str(), -1, SQLITE_TRANSIENT);
      if (it.model.empty()) sqlite3_bind_null(s, 4); else sqlite3_bind_text(s, 4, it.model.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 5, it.room.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 6, it.status.c_str(), -1, SQLITE_TRANSIENT);
      const int rc = sqlite3_step(s);
      if (rc == SQLITE_CONSTRAINT) {
        const std::string why = sqlite3_errmsg(impl_->db);
        if (why.find("items.tag") != std::string::npos) {
          return make_error(Errc::invalid_argument, impl_->path.string() + ": item '" + it.fm_id + "': tag " + it.tag + " belongs to another item; one tag per item");
        }
        if (why.find("FOREIGN KEY") != std::string::npos) {
          return make_error(Errc::invalid_argument, impl_->path.string() + ": item '" + it.fm_id + "': model '" + it.model + "' is not in the database");
        }
        return make_error(Errc::invalid_argument, impl_->path.string() + ": item '" + it.fm_id + "': " + why);
      }
      if (rc != SQLITE_DONE) return impl_->error("item '" + it.fm_id + "' not written");
    }
    return {};
  });
}

Result<std::vector<ItemRecord>> Database::items(const std::string& room) const {
  return room.empty() ? impl_->select_items("SELECT fm_id, tag, class, model, room, status FROM items ORDER BY fm_id", "")
                      : impl_->select_items("SELECT fm_id, tag, class, model, room, status FROM items WHERE room = ?1 ORDER BY fm_id", room);
}

Result<std::vector<ModelRecord>> Database::models() const {
  return impl_->select_models("SELECT name, class, geometry, mesh FROM models ORDER BY name", "");
}

Result<std::optional<ItemRecord>> Database::find_item(const std::string& key) const {
  auto found = impl_->select_items("SELECT fm_id, tag, class, model, room, status FROM items WHERE fm_id = ?1 OR tag = upper(?1)", key);
  if (!found) return std::move(found).error();
  if (found->empty()) return std::optional<ItemRecord>{};
  return std::optional<ItemRecord>{found->front()};
}

Result<std::optional<ModelRecord>> Database::find_model(const std::string& name) const {
  auto found = impl_->select_models("SELECT name, class, geometry, mesh FROM models WHERE name = ?1", name);
  if (!found) return std::move(found).error();
  if (found->empty()) return std::optional<ModelRecord>{};
  return std::optional<ModelRecord>{std::move(found->front())};
}

Result<std::int64_t> Database::start_run(const RunRecord& run) {
  std::int64_t id = 0;
  const Status s = impl_->transaction("cannot start a run", [&]() -> Status {
    auto st = impl_->prepare("INSERT INTO runs (started, site, session) VALUES (?1, ?2, ?3)");
    if (!st) return st.error();
    sqlite3_bind_text((*st)->s, 1, run.started.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text((*st)->s, 2, run.site.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text((*st)->s, 3, run.session.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step((*st)->s) != SQLITE_DONE) return impl_->error("run not written");
    id = sqlite3_last_insert_rowid(impl_->db);
    return {};
  });
  if (!s) return s.error();
  return id;
}

Status Database::add_sightings(const std::vector<Sighting>& sightings) {
  return impl_->transaction("cannot write the sightings", [&]() -> Status {
    auto st = impl_->prepare(
        "INSERT INTO sightings (run, fm_id, room, pose, d_cm, p_pct, score, time) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8) "
        "ON CONFLICT(run, fm_id) DO UPDATE SET room = excluded.room, pose = excluded.pose, d_cm = excluded.d_cm, p_pct = excluded.p_pct, "
        "score = excluded.score, time = excluded.time");
    if (!st) return st.error();
    for (const Sighting& g : sightings) {
      sqlite3_stmt* s = (*st)->s;
      sqlite3_reset(s);
      const std::string pose = pose_to_json(g.T_world_item).dump();
      sqlite3_bind_int64(s, 1, g.run);
      sqlite3_bind_text(s, 2, g.fm_id.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 3, g.room.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 4, pose.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_double(s, 5, g.d_cm);
      sqlite3_bind_double(s, 6, g.p_pct);
      sqlite3_bind_double(s, 7, g.score);
      sqlite3_bind_text(s, 8, g.time.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(s) != SQLITE_DONE) {
        return make_error(Errc::invalid_argument, impl_->path.string() + ": sighting of '" + g.fm_id + "' in run " + std::to_string(g.run) + ": " + sqlite3_errmsg(impl_->db));
      }
    }
    return {};
  });
}

Result<std::vector<RunRecord>> Database::runs() const {
  auto st = impl_->prepare("SELECT id, started, site, session FROM runs ORDER BY id");
  if (!st) return std::move(st).error();
  std::vector<RunRecord> out;
  int rc = SQLITE_ROW;
  while ((rc = sqlite3_step((*st)->s)) == SQLITE_ROW) {
    out.push_back({sqlite3_column_int64((*st)->s, 0), text_of((*st)->s, 1), text_of((*st)->s, 2), text_of((*st)->s, 3)});
  }
  if (rc != SQLITE_DONE) return impl_->error("cannot read the runs");
  return out;
}

Result<std::vector<Sighting>> Database::sightings(std::int64_t run) const {
  auto st = impl_->prepare("SELECT run, fm_id, room, pose, d_cm, p_pct, score, time FROM sightings WHERE run = ?1 ORDER BY fm_id");
  if (!st) return std::move(st).error();
  sqlite3_bind_int64((*st)->s, 1, run);
  std::vector<Sighting> out;
  int rc = SQLITE_ROW;
  while ((rc = sqlite3_step((*st)->s)) == SQLITE_ROW) {
    Sighting g;
    g.run = sqlite3_column_int64((*st)->s, 0);
    g.fm_id = text_of((*st)->s, 1);
    g.room = text_of((*st)->s, 2);
    auto pose = pose_from_json_text(text_of((*st)->s, 3), impl_->path.string() + ": sighting of '" + g.fm_id + "'");
    if (!pose) return std::move(pose).error();
    g.T_world_item = *pose;
    g.d_cm = sqlite3_column_double((*st)->s, 4);
    g.p_pct = sqlite3_column_double((*st)->s, 5);
    g.score = sqlite3_column_double((*st)->s, 6);
    g.time = text_of((*st)->s, 7);
    out.push_back(std::move(g));
  }
  if (rc != SQLITE_DONE) return impl_->error("cannot read the sightings");
  return out;
}

}  // namespace tlsbim::fmdb
