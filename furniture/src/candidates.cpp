#include "tlsbim/furniture/candidates.hpp"

#include <algorithm>
#include <map>

namespace tlsbim::furn {

Result<CandidateList> tags_to_candidates(const std::vector<TagObservation>& reads, const proc::BuildingModel& model,
                                         const fmdb::Database& db) {
  CandidateList out;
  std::map<int, std::string> room_of_station;
  for (const auto& r : model.rooms) {
    for (const int s : r.stations) room_of_station[s] = r.id;
  }
  // Per tag: reads, and per room the strongest read from a station in it.
  struct Evidence {
    int reads = 0;
    double best = -1e9;
    std::map<std::string, double> by_room;
  };
  std::map<std::string, Evidence> by_tag;
  for (const TagObservation& r : reads) {
    Evidence& e = by_tag[r.tag];
    ++e.reads;
    e.best = std::max(e.best, r.rssi_dbm);
    const auto at = room_of_station.find(r.station);
    if (at == room_of_station.end()) continue;
    auto [it, fresh] = e.by_room.emplace(at->second, r.rssi_dbm);
    if (!fresh) it->second = std::max(it->second, r.rssi_dbm);
  }
  for (const auto& [tag, e] : by_tag) {
    auto item = db.find_item(tag);
    if (!item) return std::move(item).error();
    if (!item->has_value()) {
      out.unknown_tags.push_back(tag);
      continue;
    }
    Candidate c;
    c.item = **item;
    c.reads = e.reads;
    c.best_rssi_dbm = e.best;
    if (c.item.model.empty()) {
      out.notes.push_back("item " + c.item.fm_id + " (tag " + tag + "): its record names no model; not looked for");
      continue;
    }
    auto m = db.find_model(c.item.model);
    if (!m) {
      out.notes.push_back("item " + c.item.fm_id + ": model '" + c.item.model + "' unreadable: " + m.error().message + "; not looked for");
      continue;
    }
    if (!m->has_value() || (*m)->mesh.empty()) {
      out.notes.push_back("item " + c.item.fm_id + ": model '" + c.item.model + "' has no mesh in the database; not looked for");
      continue;
    }
    c.model = **m;
    std::vector<std::pair<double, std::string>> ranked;
    for (const auto& [room, rssi] : e.by_room) ranked.emplace_back(rssi, room);
    std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
    for (const auto& [rssi, room] : ranked) c.rooms.push_back(room);
    // Rooms no station in it read the tag from: still possible (read through a wall), last.
    for (const auto& r : model.rooms) {
      if (std::find(c.rooms.begin(), c.rooms.end(), r.id) == c.rooms.end()) c.rooms.push_back(r.id);
    }
    out.candidates.push_back(std::move(c));
  }
  return out;
}

}  // namespace tlsbim::furn
