// The furniture stage of tlsbim model: tag reads -> FM records -> recognised and placed items,
// recorded as an inventory run in the FM database, with the inventory report (docs/furniture.md).
#include <chrono>
#include <cmath>
#include <map>

#include "commands.hpp"
#include "tlsbim/acquisition/session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/fmdb/database.hpp"
#include "tlsbim/furniture/candidates.hpp"
#include "tlsbim/furniture/recognise.hpp"

namespace tlsbim::app {
namespace {

namespace fs = std::filesystem;

// An item moved since the last run when it stands this far from where that run saw it.
constexpr double kMovedM = 0.05;
constexpr double kMovedDeg = 5.0;

// The smallest turn from yaw a to yaw b, degrees, where turns of `period` (radians; 0: any) change nothing.
double turn_deg(double a, double b, double period) {
  if (period <= 0.0) return 0.0;
  const double d = std::fmod(std::abs(a - b), period);
  return std::min(d, period - d) * 180.0 / M_PI;
}

}  // namespace

Result<FurnitureStage> run_furniture(const fs::path& dir, const fs::path& fm_file, const PointCloud& cloud_world, const proc::BuildingModel& model,
                                     const std::vector<Eigen::Vector3d>& stations, const std::vector<int>& station_indices,
                                     double angular_step_rad, int threads) {
  FurnitureStage out;
  auto db = fmdb::Database::open(fm_file);
  if (!db) return std::move(db).error();
  auto session = acq::read_session(dir / "session");
  if (!session) {
    out.notes.push_back("furniture: no session with tag reads next to the cloud (" + session.error().message + "); no items looked for");
    return out;
  }
  // Reads, by the position of their station among the registered ones.
  std::map<int, int> position_of;
  for (std::size_t k = 0; k < station_indices.size(); ++k) position_of[station_indices[k]] = static_cast<int>(k);
  std::vector<furn::TagObservation> reads;
  for (const auto& st : session->stations) {
    const auto at = position_of.find(st.index);
    for (const auto& r : st.tag_reads) {
      if (r.rssi_dbm) reads.push_back({r.id, *r.rssi_dbm, at == position_of.end() ? -1 : at->second});  // read_session requires it
    }
  }
  auto candidates = furn::tags_to_candidates(reads, model, *db);
  if (!candidates) return std::move(candidates).error();
  furn::FurnitureConfig config;
  config.threads = threads;
  config.angular_step_rad = angular_step_rad;
  out.result = furn::recognise_furniture(cloud_world, model, stations, candidates->candidates, config);
  out.unknown_tags = candidates->unknown_tags;
  for (const auto& n : candidates->notes) out.notes.push_back(n);
  for (const auto& n : out.result.notes) out.notes.push_back(n);
  for (const auto& t : out.unknown_tags) out.notes.push_back("tag " + t + ": read, but no FM record holds it");

  // The run and its sightings, then the report against the run before.
  auto runs = db->runs();
  if (!runs) return std::move(runs).error();
  std::vector<fmdb::Sighting> before;
  if (!runs->empty()) {
    auto last = db->sightings(runs->back().id);
    if (!last) return std::move(last).error();
    before = std::move(last).value();
  }
  auto run = db->start_run({0, acq::utc_now_iso8601(), session->scene, (dir / "session").string()});
  if (!run) return std::move(run).error();
  out.run = *run;
  std::vector<fmdb::Sighting> seen;
  for (const auto& p : out.result.placed) seen.push_back({*run, p.fm_id, p.room, p.T_world_item, p.d_cm, p.p_pct, p.score, acq::utc_now_iso8601()});
  if (Status s = db->add_sightings(seen); !s) return s.error();

  // Which FM room each model room is: the one most of its items are recorded in.
  auto items = db->items();
  if (!items) return std::move(items).error();
  auto models = db->models();
  if (!models) return std::move(models).error();
  std::map<std::string, double> yaw_period_of;  // model name -> the turn that leaves its shape as it was
  for (const auto& m : *models) yaw_period_of[m.name] = furn::shape_yaw_period(m);
  std::map<std::string, std::string> fm_room_of_item, model_of_item;
  for (const auto& it : *items) {
    fm_room_of_item[it.fm_id] = it.room;
    model_of_item[it.fm_id] = it.model;
  }
  // Moved: no item of its model stood where it stands now at the last run. Items of one model
  // look alike and their tags are read through the whole room, so two identical tables that
  // came out the other way round between two runs (each fitted where the other was) have not
  // moved: each place is matched to a sighting of the model there, its own first.
  const auto apart = [&](const fmdb::Sighting& b, const furn::Placement& p) {
    const double moved = (b.T_world_item.translation() - p.T_world_item.translation()).norm();
    // Turned, up to the model's symmetry: a round basket never turns, a table turned half way is where it was.
    const auto period = yaw_period_of.find(p.model);
    const double turned = turn_deg(yaw_of(b.T_world_item), yaw_of(p.T_world_item), period == yaw_period_of.end() ? 2.0 * M_PI : period->second);
    return std::pair{moved, turned};
  };
  const auto within = [&](const fmdb::Sighting& b, const furn::Placement& p) {
    const auto [moved, turned] = apart(b, p);
    return model_of_item[b.fm_id] == p.model && moved <= kMovedM && turned <= kMovedDeg;
  };
  std::vector<char> place_matched(out.result.placed.size(), 0), sighting_used(before.size(), 0);
  for (int own_first = 1; own_first >= 0; --own_first) {
    for (std::size_t i = 0; i < out.result.placed.size(); ++i) {
      for (std::size_t j = 0; j < before.size() && !place_matched[i]; ++j) {
        if (sighting_used[j] || (own_first && before[j].fm_id != out.result.placed[i].fm_id) || !within(before[j], out.result.placed[i])) continue;
        place_matched[i] = sighting_used[j] = 1;
      }
    }
  }
  std::map<std::string, std::map<std::string, int>> votes;
  for (const auto& p : out.result.placed) ++votes[p.room][fm_room_of_item[p.fm_id]];
  std::map<std::string, std::string> fm_name;
  for (const auto& [room, v] : votes) {
    int best = 0;
    for (const auto& [name, n] : v) {
      if (n > best) {
        best = n;
        fm_name[room] = name;
      }
    }
  }
  nlohmann::json rooms = nlohmann::json::object();
  for (const auto& r : model.rooms) rooms[r.id] = {{"fm_room", fm_name.count(r.id) ? fm_name[r.id] : ""}, {"seen", nlohmann::json::array()},
                                                   {"elsewhere_in_records", nlohmann::json::array()}, {"moved", nlohmann::json::array()}};
  for (std::size_t i = 0; i < out.result.placed.size(); ++i) {
    const furn::Placement& p = out.result.placed[i];
    nlohmann::json item = {{"fm_id", p.fm_id}, {"tag", p.tag}, {"class", p.cls}, {"model", p.model}, {"T_world_item", pose_to_json(p.T_world_item)},
                           {"d_cm", p.d_cm}, {"P_pct", p.p_pct}};
    out.json.push_back({{"fm_id", p.fm_id}, {"tag", p.tag}, {"class", p.cls}, {"model", p.model}, {"room", p.room},
                        {"T_world_item", pose_to_json(p.T_world_item)}, {"d_cm", p.d_cm}, {"P_pct", p.p_pct}, {"score", p.score}, {"how", p.how}});
    rooms[p.room]["seen"].push_back(item);
    const std::string recorded = fm_room_of_item[p.fm_id];
    if (!fm_name[p.room].empty() && recorded != fm_name[p.room]) {
      rooms[p.room]["elsewhere_in_records"].push_back({{"fm_id", p.fm_id}, {"recorded_room", recorded}});
    }
    for (const auto& b : before) {
      if (b.fm_id != p.fm_id || place_matched[i]) continue;
      const auto [moved, turned] = apart(b, p);
      rooms[p.room]["moved"].push_back({{"fm_id", p.fm_id}, {"moved_m", moved}, {"turned_deg", turned}});
      out.moved.push_back(p.fm_id);
    }
  }
  // Seen last run, not seen now although the database still holds them: removed (or hidden).
  std::vector<std::string> gone;
  for (const auto& b : before) {
    const bool now = std::any_of(out.result.placed.begin(), out.result.placed.end(), [&](const furn::Placement& p) { return p.fm_id == b.fm_id; });
    const bool tagged = std::any_of(candidates->candidates.begin(), candidates->candidates.end(), [&](const furn::Candidate& c) { return c.item.fm_id == b.fm_id; });
    if (!now && !tagged) gone.push_back(b.fm_id);
  }
  out.gone = gone;
  out.report = {{"run", *run},
                {"previous_run", runs->empty() ? nlohmann::json(nullptr) : nlohmann::json(runs->back().id)},
                {"rooms", rooms},
                {"tagged_not_found", out.result.not_found},
                {"tags_without_record", out.unknown_tags},
                {"not_seen_since_last_run", gone},
                {"moved_tolerance", {{"m", kMovedM}, {"deg", kMovedDeg}}}};
  if (Status s = write_json(dir / "inventory.json", out.report); !s) return s.error();
  return out;
}

}  // namespace tlsbim::app
