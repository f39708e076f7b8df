// Import and export of the FM records: CSV for the items (the columns an FM manager keeps in a
// spreadsheet, COBie-like: FMId, TagEPC, Class, Model, Room, Status) and JSON for everything
// (`tlsbim-fmdb/1`: models with their geometry and mesh, items). docs/fmdb.md.
#pragma once

#include <filesystem>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/fmdb/records.hpp"

namespace tlsbim::fmdb {

struct Exchange {
  std::vector<ModelRecord> models;
  std::vector<ItemRecord> items;
};

// Errors name the file and the line (CSV) or the key (JSON).
Result<std::vector<ItemRecord>> read_items_csv(const std::filesystem::path& path);
Status write_items_csv(const std::filesystem::path& path, const std::vector<ItemRecord>& items);
Result<Exchange> read_exchange_json(const std::filesystem::path& path);
Status write_exchange_json(const std::filesystem::path& path, const Exchange& exchange);

}  // namespace tlsbim::fmdb
