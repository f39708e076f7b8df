#include "tlsbim/acquisition/session.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <nlohmann/json.hpp>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/pose_json.hpp"

namespace tlsbim::acq {
namespace {

using nlohmann::json;

constexpr const char* kManifest = "session.json";

json to_json(const SessionManifest& m) {
  json plan = json::array();
  for (const auto& p : m.plan) {
    plan.push_back(std::isfinite(p.z()) ? json::array({p.x(), p.y(), p.z()}) : json::array({p.x(), p.y()}));
  }
  json stations = json::array();
  for (const auto& s : m.stations) {
    const Eigen::Vector3d t = s.T_world_scan_odometry.translation();
    json reads = json::array();
    for (const auto& r : s.tag_reads) {
      reads.push_back({{"tag", r.tag}, {"rssi_dbm", r.rssi_dbm}, {"antenna", r.antenna}, {"time_s", r.time_s}});
    }
    stations.push_back({{"index", s.index},
                        {"status", s.status},
                        {"scan", s.scan_file},
                        {"points", s.points},
                        {"T_world_scan_odometry", pose_to_json(s.T_world_scan_odometry)},
                        {"odometry", {{"x", t.x()}, {"y", t.y()}, {"z", t.z()}, {"yaw_deg", rad_to_deg(yaw_of(s.T_world_scan_odometry))}}},
                        {"tag_reads", reads}});
    if (!s.failure.empty()) stations.back()["failure"] = s.failure;
    if (s.attempts != 1) stations.back()["attempts"] = s.attempts;
    if (!s.source.empty()) stations.back()["source"] = s.source;
    if (s.inclination) {
      stations.back()["inclination"] = {{"x_deg", rad_to_deg(s.inclination->x_rad)}, {"y_deg", rad_to_deg(s.inclination->y_rad)}};
    }
  }
  json devices = json::object();
  for (const auto& [name, what] : m.devices) devices[name] = what;
  json doc = {{"format", m.format},
          {"scene", m.scene},
          {"scene_file", m.scene_file},
          {"seed", m.seed},
          {"created_utc", m.created_utc},
          {"acquisition", m.acquisition},
          {"T_base_scanner", pose_to_json(m.T_base_scanner)},
          {"plan", plan},
          {"devices", devices},
          {"stations", stations}};
  if (m.scanner) {
    doc["scanner"] = {{"horizontal_step_deg", m.scanner->horizontal_step_deg},
                      {"vertical_step_deg", m.scanner->vertical_step_deg},
                      {"vertical_fov_deg", {m.scanner->vertical_fov_min_deg, m.scanner->vertical_fov_max_deg}},
                      {"max_range", m.scanner->max_range},
                      {"frame", "scanner: origin at the optical centre, x at horizontal angle 0, z up"}};
  }
  return doc;
}

// Reads a typed value, naming file and key when it is missing or of the wrong type.
template <class T>
Result<T> get(const json& j, const std::string& key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) return make_error(Errc::invalid_data, where + ": missing '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    return make_error(Errc::invalid_data, where + "." + key + ": wrong type");
  }
}

}  // namespace

std::string scan_file_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "scans/%03d.pcd", index);
  return buf;
}

std::string tag_file_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "tags/%03d.json", index);
  return buf;
}

std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Result<SessionWriter> SessionWriter::create(const std::filesystem::path& dir, SessionManifest manifest) {
  if (std::filesystem::exists(dir / kManifest)) {
    return make_error(Errc::invalid_argument, (dir / kManifest).string() + ": a session is already stored here; choose another output directory");
  }
  if (Status s = ensure_directory(dir / "scans"); !s) return s.error();
  SessionWriter writer(dir, std::move(manifest));
  if (Status s = writer.write_manifest(); !s) return s.error();
  return writer;
}

Status SessionWriter::add_station(StationRecord record, const PointCloud& cloud_scanner) {
  record.scan_file = scan_file_name(record.index);
  record.points = cloud_scanner.size();
  if (Status s = write_pcd(dir_ / record.scan_file, cloud_scanner); !s) return s;
  manifest_.stations.push_back(std::move(record));
  return write_manifest();
}

Result<SessionWriter> SessionWriter::open(const std::filesystem::path& dir) {
  auto manifest = read_session(dir);
  if (!manifest) return std::move(manifest).error();
  if (Status s = ensure_directory(dir / "scans"); !s) return s.error();
  return SessionWriter(dir, std::move(manifest).value());
}

Status SessionWriter::write_scan(int index, const PointCloud& cloud_scanner) const {
  return write_pcd(dir_ / scan_file_name(index), cloud_scanner);
}

Status SessionWriter::write_tags(int index, const std::vector<TagRead>& reads) const {
  if (Status s = ensure_directory(dir_ / "tags"); !s) return s;
  json list = json::array();
  for (const auto& r : reads) list.push_back({{"tag", r.tag}, {"rssi_dbm", r.rssi_dbm}, {"antenna", r.antenna}, {"time_s", r.time_s}});
  return write_json(dir_ / tag_file_name(index), {{"station", index}, {"tag_reads", list}});
}

Result<std::vector<TagRead>> SessionWriter::read_tags(int index) const {
  const auto path = dir_ / tag_file_name(index);
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  if (!doc->contains("tag_reads") || !(*doc)["tag_reads"].is_array()) return make_error(Errc::invalid_data, path.string() + ": missing 'tag_reads'");
  std::vector<TagRead> reads;
  for (const auto& t : (*doc)["tag_reads"]) {
    reads.push_back({t.value("tag", ""), t.value("rssi_dbm", 0.0), t.value("antenna", 1), t.value("time_s", 0.0)});
  }
  return reads;
}

Status SessionWriter::put_station(StationRecord record) {
  auto& list = manifest_.stations;
  std::erase_if(list, [&](const StationRecord& r) { return r.index == record.index; });
  const auto at = std::find_if(list.begin(), list.end(), [&](const StationRecord& r) { return r.index > record.index; });
  list.insert(at, std::move(record));
  return write_manifest();
}

Status SessionWriter::set_devices(std::vector<std::pair<std::string, std::string>> devices) {
  manifest_.devices = std::move(devices);
  return write_manifest();
}

Status SessionWriter::write_manifest() const { return write_json(dir_ / kManifest, to_json(manifest_)); }

Result<SessionManifest> read_session(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / kManifest;
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  const json& j = doc.value();
  const std::string where = path.string();
  SessionManifest m;
  auto format = get<std::string>(j, "format", where);
  if (!format) return std::move(format).error();
  if (format.value() != "tlsbim-session/1") return make_error(Errc::invalid_data, where + ".format: unsupported '" + format.value() + "'");
  auto scene = get<std::string>(j, "scene", where);
  if (!scene) return std::move(scene).error();
  m.scene = scene.value();
  if (auto seed = get<std::uint64_t>(j, "seed", where)) m.seed = seed.value();
  if (auto file = get<std::string>(j, "scene_file", where)) m.scene_file = file.value();
  if (auto created = get<std::string>(j, "created_utc", where)) m.created_utc = created.value();
  if (auto acquisition = get<std::string>(j, "acquisition", where)) m.acquisition = acquisition.value();
  if (j.contains("scanner")) {
    const json& s = j["scanner"];
    const std::string ws = where + ".scanner";
    auto h = get<double>(s, "horizontal_step_deg", ws);
    auto v = get<double>(s, "vertical_step_deg", ws);
    if (!h) return std::move(h).error();
    if (!v) return std::move(v).error();
    m.scanner = ScannerProgram{};
    m.scanner->horizontal_step_deg = h.value();
    m.scanner->vertical_step_deg = v.value();
    if (auto fov = get<std::vector<double>>(s, "vertical_fov_deg", ws); fov && fov->size() == 2) {
      m.scanner->vertical_fov_min_deg = (*fov)[0];
      m.scanner->vertical_fov_max_deg = (*fov)[1];
    }
    if (auto r = get<double>(s, "max_range", ws)) m.scanner->max_range = r.value();
  }
  if (j.contains("T_base_scanner")) {
    auto T = pose_from_json(j, "T_base_scanner", where);
    if (!T) return std::move(T).error();
    m.T_base_scanner = T.value();
  }
  auto stations = get<json>(j, "stations", where);
  if (!stations) return std::move(stations).error();
  if (!stations->is_array()) return make_error(Errc::invalid_data, where + ".stations: expected a list");
  for (std::size_t i = 0; i < stations->size(); ++i) {
    const json& s = (*stations)[i];
    const std::string ws = where + ".stations[" + std::to_string(i) + "]";
    StationRecord r;
    auto index = get<int>(s, "index", ws);
    auto scan = get<std::string>(s, "scan", ws);
    auto points = get<std::size_t>(s, "points", ws);
    auto T = pose_from_json(s, "T_world_scan_odometry", ws);
    if (!index) return std::move(index).error();
    if (!scan) return std::move(scan).error();
    if (!points) return std::move(points).error();
    if (!T) return std::move(T).error();
    r.index = index.value();
    r.scan_file = scan.value();
    r.points = points.value();
    r.T_world_scan_odometry = T.value();
    if (auto status = get<std::string>(s, "status", ws)) r.status = status.value();
    r.failure = s.value("failure", "");
    r.attempts = s.value("attempts", 1);
    if (s.contains("inclination")) {
      const json& inc = s["inclination"];
      auto x = get<double>(inc, "x_deg", ws + ".inclination");
      auto y = get<double>(inc, "y_deg", ws + ".inclination");
      if (!x) return std::move(x).error();
      if (!y) return std::move(y).error();
      if (!std::isfinite(x.value()) || !std::isfinite(y.value()) || std::abs(x.value()) > 45.0 || std::abs(y.value()) > 45.0) {
        return make_error(Errc::invalid_data, ws + ".inclination: angles must be finite and within 45 degrees");
      }
      r.inclination = Inclination{deg_to_rad(x.value()), deg_to_rad(y.value())};
    }
    r.source = s.value("source", "");
    if (std::any_of(m.stations.begin(), m.stations.end(), [&](const StationRecord& o) { return o.index == r.index; })) {
      return make_error(Errc::invalid_data, ws + ": station index " + std::to_string(r.index) + " appears twice");
    }
    if (r.status != "done" && r.status != "failed") return make_error(Errc::invalid_data, ws + ".status: '" + r.status + "' is neither done nor failed");
    if (r.status == "done") {
      if (r.scan_file.empty()) return make_error(Errc::invalid_data, ws + ".scan: empty for a finished station");
      if (!std::filesystem::is_regular_file(dir / r.scan_file)) {
        return make_error(Errc::not_found, ws + ": scan file " + (dir / r.scan_file).string() + " is missing");
      }
      auto count = pcd_point_count(dir / r.scan_file);
      if (!count) return make_error(Errc::invalid_data, ws + ": " + count.error().message);
      if (*count != r.points) {
        return make_error(Errc::invalid_data, ws + ".points: the manifest says " + std::to_string(r.points) + ", " + (dir / r.scan_file).string() +
                                                  " holds " + std::to_string(*count));
      }
    }
    if (s.contains("tag_reads") && s["tag_reads"].is_array()) {
      for (const auto& t : s["tag_reads"]) {
        TagRead read;
        read.tag = t.value("tag", "");
        read.rssi_dbm = t.value("rssi_dbm", 0.0);
        read.antenna = t.value("antenna", 1);
        read.time_s = t.value("time_s", 0.0);
        r.tag_reads.push_back(read);
      }
    }
    m.stations.push_back(std::move(r));
  }
  if (j.contains("devices") && j["devices"].is_object()) {
    for (const auto& [name, what] : j["devices"].items()) m.devices.emplace_back(name, what.is_string() ? what.get<std::string>() : what.dump());
  }
  if (j.contains("plan") && j["plan"].is_array()) {
    for (const auto& p : j["plan"]) {
      if (p.is_array() && p.size() >= 2) {
        m.plan.emplace_back(p[0].get<double>(), p[1].get<double>(), p.size() > 2 ? p[2].get<double>() : std::nan(""));
      }
    }
  }
  return m;
}

}  // namespace tlsbim::acq
