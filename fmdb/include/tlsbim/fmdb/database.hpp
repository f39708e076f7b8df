// The FM database: one SQLite file that other tools open (`sqlite3 site.fmdb .tables`).
// Durability: every write is one transaction, so a crash or an error leaves the file as it
// was before the write (SQLite's rollback journal); a refused write changes nothing. The
// schema's version is PRAGMA user_version; opening migrates an older file step by step in
// one transaction and refuses a newer one, naming both versions (docs/fmdb.md).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/fmdb/records.hpp"

namespace tlsbim::fmdb {

inline constexpr int kSchemaVersion = 1;

enum class OpenMode { existing, create };

class Database {
 public:
  // `create`: a missing file is made with the current schema; `existing`: it must be there.
  static Result<Database> open(const std::filesystem::path& path, OpenMode mode = OpenMode::existing);
  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  ~Database();

  const std::filesystem::path& path() const;
  int schema_version() const;

  // Inserts or replaces, all or nothing. Items: the class must be known and the model (when
  // given) in the database or among `models` of the same import; one tag per item.
  Status put(const std::vector<ModelRecord>& models, const std::vector<ItemRecord>& items);

  Result<std::vector<ItemRecord>> items(const std::string& room = "") const;
  Result<std::vector<ModelRecord>> models() const;
  // By FM id or by tag; nullopt when neither is known.
  Result<std::optional<ItemRecord>> find_item(const std::string& fm_id_or_tag) const;
  Result<std::optional<ModelRecord>> find_model(const std::string& name) const;

  Result<std::int64_t> start_run(const RunRecord& run);
  Status add_sightings(const std::vector<Sighting>& sightings);  // all or nothing
  Result<std::vector<RunRecord>> runs() const;
  Result<std::vector<Sighting>> sightings(std::int64_t run) const;

 private:
  struct Impl;
  explicit Database(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tlsbim::fmdb
