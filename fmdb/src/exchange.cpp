#include "tlsbim/fmdb/exchange.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "geometry_json.hpp"
#include "tlsbim/common/file_io.hpp"

namespace tlsbim::fmdb {
namespace {

// The items CSV's columns, in the order we write them; `required` ones must be in a file read.
struct Column {
  const char* name;
  std::string ItemRecord::*field;
  bool required;
};
const Column kColumns[] = {
    {"FMId", &ItemRecord::fm_id, true},   {"TagEPC", &ItemRecord::tag, true}, {"Class", &ItemRecord::cls, true},
    {"Model", &ItemRecord::model, true},  {"Room", &ItemRecord::room, true},  {"Status", &ItemRecord::status, false},
};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// One CSV record (RFC 4180: quoted fields, doubled quotes, commas inside quotes).
Result<std::vector<std::string>> split_csv(const std::string& line, const std::string& where) {
  std::vector<std::string> out;
  std::string cell;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(trim(cell));
      cell.clear();
    } else {
      cell += c;
    }
  }
  if (quoted) return make_error(Errc::parse_error, where + ": a quoted field is not closed");
  out.push_back(trim(cell));
  return out;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

Result<std::vector<ItemRecord>> read_items_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return make_error(Errc::io_error, path.string() + ": cannot open");
  std::string line;
  std::size_t line_no = 0;
  std::map<std::string, std::size_t> index;  // column (lower case) -> position
  std::size_t header_size = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!trim(line).empty() && trim(line)[0] != '#') break;
  }
  if (trim(line).empty()) return make_error(Errc::invalid_data, path.string() + ": no header line (FMId,TagEPC,Class,Model,Room[,Status])");
  {
    auto header = split_csv(line, path.string() + ":" + std::to_string(line_no));
    if (!header) return std::move(header).error();
    header_size = header->size();
    for (std::size_t k = 0; k < header->size(); ++k) index[lower((*header)[k])] = k;
    for (const Column& c : kColumns) {
      if (c.required && !index.count(lower(c.name))) {
        return make_error(Errc::invalid_data, path.string() + ":" + std::to_string(line_no) + ": the header has no '" + c.name +
                                                  "' column (columns: FMId,TagEPC,Class,Model,Room[,Status])");
      }
    }
  }
  std::vector<ItemRecord> items;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty() || trim(line)[0] == '#') continue;
    const std::string where = path.string() + ":" + std::to_string(line_no);
    auto cells = split_csv(line, where);
    if (!cells) return std::move(cells).error();
    if (cells->size() != header_size) {
      return make_error(Errc::invalid_data, where + ": " + std::to_string(cells->size()) + " fields, the header has " + std::to_string(header_size));
    }
    ItemRecord r;
    for (const Column& c : kColumns) {
      const auto at = index.find(lower(c.name));
      if (at != index.end()) r.*c.field = (*cells)[at->second];
    }
    if (r.fm_id.empty()) return make_error(Errc::invalid_data, where + ": FMId is empty");
    if (r.status.empty()) r.status = "in use";
    std::transform(r.tag.begin(), r.tag.end(), r.tag.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    r.cls = lower(r.cls);
    items.push_back(std::move(r));
  }
  return items;
}

Status write_items_csv(const std::filesystem::path& path, const std::vector<ItemRecord>& items) {
  std::ostringstream out;
  for (std::size_t k = 0; k < std::size(kColumns); ++k) out << (k ? "," : "") << kColumns[k].name;
  out << "\n";
  for (const ItemRecord& r : items) {
    for (std::size_t k = 0; k < std::size(kColumns); ++k) out << (k ? "," : "") << csv_field(r.*kColumns[k].field);
    out << "\n";
  }
  return write_file_atomically(path, out.str());
}

Result<Exchange> read_exchange_json(const std::filesystem::path& path) {
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  const nlohmann::json& j = *doc;
  const std::string file = path.string();
  if (!j.is_object() || j.value("format", "") != "tlsbim-fmdb/1") return make_error(Errc::invalid_data, file + ": 'format' is not \"tlsbim-fmdb/1\"");
  Exchange ex;
  const auto text = [&](const nlohmann::json& o, const char* key, const std::string& who, bool required) -> Result<std::string> {
    if (!o.contains(key)) {
      if (required) return make_error(Errc::invalid_data, who + ": no '" + key + "'");
      return std::string();
    }
    if (!o[key].is_string()) return make_error(Errc::invalid_data, who + ": '" + key + "' is not text");
    return o[key].get<std::string>();
  };
  if (j.contains("models")) {
    if (!j["models"].is_array()) return make_error(Errc::invalid_data, file + ": 'models' is not a list");
    for (std::size_t i = 0; i < j["models"].size(); ++i) {
      const auto& m = j["models"][i];
      const std::string who = file + ": models[" + std::to_string(i) + "]";
      if (!m.is_object()) return make_error(Errc::invalid_data, who + " is not an object");
      ModelRecord r;
      auto name = text(m, "name", who, true);
      if (!name) return std::move(name).error();
      r.name = *name;
      auto cls = text(m, "class", who, true);
      if (!cls) return std::move(cls).error();
      r.cls = *cls;
      auto g = geometry_from_json(m.value("geometry", nlohmann::json::object()), who + " (" + r.name + ")");
      if (!g) return std::move(g).error();
      r.geometry = *g;
      if (!m.contains("mesh")) return make_error(Errc::invalid_data, who + " (" + r.name + "): no 'mesh'");
      auto mesh = mesh_from_json(m["mesh"], who + " (" + r.name + ")");
      if (!mesh) return std::move(mesh).error();
      r.mesh = std::move(mesh).value();
      ex.models.push_back(std::move(r));
    }
  }
  if (j.contains("items")) {
    if (!j["items"].is_array()) return make_error(Errc::invalid_data, file + ": 'items' is not a list");
    for (std::size_t i = 0; i < j["items"].size(); ++i) {
      const auto& o = j["items"][i];
      const std::string who = file + ": items[" + std::to_string(i) + "]";
      if (!o.is_object()) return make_error(Errc::invalid_data, who + " is not an object");
      ItemRecord r;
      for (const auto& [key, field, required] : {std::tuple{"fm_id", &ItemRecord::fm_id, true}, std::tuple{"tag", &ItemRecord::tag, false},
                                                  std::tuple{"class", &ItemRecord::cls, true}, std::tuple{"model", &ItemRecord::model, false},
                                                  std::tuple{"room", &ItemRecord::room, false}, std::tuple{"status", &ItemRecord::status, false}}) {
        auto v = text(o, key, who, required);
        if (!v) return std::move(v).error();
        if (!v->empty() || required) r.*field = *v;
      }
      ex.items.push_back(std::move(r));
    }
  }
  return ex;
}

Status write_exchange_json(const std::filesystem::path& path, const Exchange& ex) {
  nlohmann::json models = nlohmann::json::array(), items = nlohmann::json::array();
  for (const ModelRecord& m : ex.models) {
    models.push_back({{"name", m.name}, {"class", m.cls}, {"geometry", geometry_to_json(m.geometry)}, {"mesh", mesh_to_json(m.mesh)}});
  }
  for (const ItemRecord& r : ex.items) {
    items.push_back({{"fm_id", r.fm_id}, {"tag", r.tag}, {"class", r.cls}, {"model", r.model}, {"room", r.room}, {"status", r.status}});
  }
  const nlohmann::json doc = {{"format", "tlsbim-fmdb/1"}, {"models", models}, {"items", items}};
  return write_file_atomically(path, doc.dump(1) + "\n");
}

}  // namespace tlsbim::fmdb
