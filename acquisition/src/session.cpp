#include "tlsbim/acquisition/session.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <nlohmann/json.hpp>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/pcd_io.hpp"
#include "tlsbim/common/json_fields.hpp"
#include "tlsbim/common/pose_json.hpp"

namespace tlsbim::acq {
namespace {

using nlohmann::json;

constexpr const char* kManifest = "session.json";

// The session keeps only reads with an RSSI (TagInventory discards a round without), so the
// files always carry one.
json tag_reads_json(const std::vector<TagRead>& reads) {
  json list = json::array();
  for (const auto& r : reads) {
    json read = {{"tag", r.id}, {"tr_type", r.tr_type}, {"antenna", r.antenna}, {"time_s", r.time_s}};
    if (r.rssi_dbm) read["rssi_dbm"] = *r.rssi_dbm;  // never absent here; if it were, reading says "missing"
    list.push_back(std::move(read));
  }
  return list;
}

json to_json(const SessionManifest& m) {
  json plan = json::array();
  for (const auto& p : m.plan) {
    plan.push_back(std::isfinite(p.z()) ? json::array({p.x(), p.y(), p.z()}) : json::array({p.x(), p.y()}));
  }
  json stations = json::array();
  for (const auto& s : m.stations) {
    const Eigen::Vector3d t = s.T_world_scan_odometry.translation();
    const json reads = tag_reads_json(s.tag_reads);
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
                      {"max_range", m.scanner->max_range_m},
                      {"frame", "scanner: origin at the optical centre, x at horizontal angle 0, z up"}};
  }
  return doc;
}

// One tag read from session.json or tags/NNN.json; the RSSI is required (a missing one is not 0 dBm).
Result<TagRead> tag_read_of(const json& j, const std::string& where) {
  auto f = JsonFields::of(j, where);
  if (!f) return std::move(f).error();
  auto tag = f->string("tag");
  auto tr_type = f->integer_or("tr_type", 0, 0, 255);
  auto rssi = f->number("rssi_dbm");
  auto antenna = f->integer_or("antenna", 0, 0, 64);
  auto time_s = f->number_or("time_s", 0.0);
  if (!tag) return std::move(tag).error();
  if (!tr_type) return std::move(tr_type).error();
  if (!rssi) return std::move(rssi).error();
  if (!antenna) return std::move(antenna).error();
  if (!time_s) return std::move(time_s).error();
  return TagRead{.id = std::move(tag).value(),
                 .tr_type = static_cast<std::uint8_t>(*tr_type),
                 .rssi_dbm = *rssi,
                 .antenna = static_cast<int>(*antenna),
                 .time_s = *time_s};
}

Result<std::vector<TagRead>> tag_reads_of(const json& list, const std::string& where) {
  if (!list.is_array()) return make_error(Errc::invalid_data, where + ": expected a list of tag reads");
  std::vector<TagRead> reads;
  for (std::size_t k = 0; k < list.size(); ++k) {
    auto read = tag_read_of(list[k], where + "[" + std::to_string(k) + "]");
    if (!read) return std::move(read).error();
    reads.push_back(std::move(read).value());
  }
  return reads;
}

Result<ScannerProgram> scanner_of(const json& j, const std::string& where) {
  auto f = JsonFields::of(j, where);
  if (!f) return std::move(f).error();
  auto h = f->number("horizontal_step_deg");
  auto v = f->number("vertical_step_deg");
  if (!h) return std::move(h).error();
  if (!v) return std::move(v).error();
  ScannerProgram p;
  p.horizontal_step_deg = *h;
  p.vertical_step_deg = *v;
  if (f->has("vertical_fov_deg")) {
    const json& fov = j["vertical_fov_deg"];
    if (!fov.is_array() || fov.size() != 2 || !fov[0].is_number() || !fov[1].is_number()) {
      return make_error(Errc::invalid_data, f->name("vertical_fov_deg") + ": expected [min, max] in degrees");
    }
    p.vertical_fov_min_deg = fov[0].get<double>();
    p.vertical_fov_max_deg = fov[1].get<double>();
  }
  auto range = f->number_or("max_range", p.max_range_m);
  if (!range) return std::move(range).error();
  p.max_range_m = *range;
  return p;
}

Result<StationRecord> station_of(const json& j, const std::string& where, const std::filesystem::path& dir) {
  auto f = JsonFields::of(j, where);
  if (!f) return std::move(f).error();
  auto index = f->integer("index", 0, kMaxStationIndex);
  auto scan = f->string("scan");
  auto points = f->integer("points", 0);
  auto T = pose_from_json(j, "T_world_scan_odometry", where);
  auto status = f->string_or("status", "done");
  auto failure = f->string_or("failure", "");
  auto attempts = f->integer_or("attempts", 1, 0, 1000000);
  auto source = f->string_or("source", "");
  for (const Error* e : {index ? nullptr : &index.error(), scan ? nullptr : &scan.error(), points ? nullptr : &points.error(),
                         T ? nullptr : &T.error(), status ? nullptr : &status.error(), failure ? nullptr : &failure.error(),
                         attempts ? nullptr : &attempts.error(), source ? nullptr : &source.error()}) {
    if (e) return *e;
  }
  StationRecord r;
  r.index = static_cast<int>(*index);
  r.scan_file = *scan;
  r.points = static_cast<std::size_t>(*points);
  r.T_world_scan_odometry = *T;
  r.status = *status;
  r.failure = *failure;
  r.attempts = static_cast<int>(*attempts);
  r.source = *source;
  if (f->has("inclination")) {
    auto inc = JsonFields::of(j["inclination"], where + ".inclination");
    if (!inc) return std::move(inc).error();
    auto x = inc->number("x_deg");
    auto y = inc->number("y_deg");
    if (!x) return std::move(x).error();
    if (!y) return std::move(y).error();
    if (std::abs(*x) > 45.0 || std::abs(*y) > 45.0) return make_error(Errc::invalid_data, where + ".inclination: angles must be within 45 degrees");
    r.inclination = Inclination{deg_to_rad(*x), deg_to_rad(*y)};
  }
  if (r.status != "done" && r.status != "failed") return make_error(Errc::invalid_data, where + ".status: '" + printable(r.status) + "' is neither done nor failed");
  if (r.status == "done") {
    if (r.scan_file.empty()) return make_error(Errc::invalid_data, where + ".scan: empty for a finished station");
    if (!std::filesystem::is_regular_file(dir / r.scan_file)) {
      return make_error(Errc::not_found, where + ": scan file " + (dir / r.scan_file).string() + " is missing");
    }
    auto count = pcd_point_count(dir / r.scan_file);
    if (!count) return make_error(Errc::invalid_data, where + ": " + count.error().message);
    if (*count != r.points) {
      return make_error(Errc::invalid_data, where + ".points: the manifest says " + std::to_string(r.points) + ", " + (dir / r.scan_file).string() +
                                                " holds " + std::to_string(*count));
    }
  }
  if (f->has("tag_reads")) {
    auto reads = tag_reads_of(j["tag_reads"], where + ".tag_reads");
    if (!reads) return std::move(reads).error();
    r.tag_reads = std::move(reads).value();
  }
  return r;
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
  return write_json(dir_ / tag_file_name(index), {{"station", index}, {"tag_reads", tag_reads_json(reads)}});
}

Result<std::vector<TagRead>> SessionWriter::read_tags(int index) const {
  const auto path = dir_ / tag_file_name(index);
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  auto f = JsonFields::of(*doc, path.string());
  if (!f) return std::move(f).error();
  if (!f->has("tag_reads")) return make_error(Errc::invalid_data, f->name("tag_reads") + ": missing");
  return tag_reads_of((*doc)["tag_reads"], f->name("tag_reads"));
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

namespace {

// format, scene, seed, scene_file, created_utc, acquisition.
Status header_of(const JsonFields& f, const json& j, SessionManifest& m) {
  auto format = f.string("format");
  if (!format) return std::move(format).error();
  if (*format != "tlsbim-session/1") return make_error(Errc::invalid_data, f.name("format") + ": unsupported '" + printable(*format) + "'");
  auto scene = f.string("scene");
  // A seed is any 64-bit unsigned number (integer() stops at 2^63 - 1).
  const bool seed_ok = !f.has("seed") || j["seed"].is_number_unsigned();
  Result<std::uint64_t> seed = seed_ok ? Result<std::uint64_t>(j.value("seed", std::uint64_t{0}))
                                       : Result<std::uint64_t>(make_error(Errc::invalid_data, f.name("seed") + ": expected an unsigned 64-bit integer"));
  auto scene_file = f.string_or("scene_file", "");
  auto created = f.string_or("created_utc", "");
  auto acquisition = f.string_or("acquisition", m.acquisition);
  for (const Error* e : {scene ? nullptr : &scene.error(), seed ? nullptr : &seed.error(), scene_file ? nullptr : &scene_file.error(),
                         created ? nullptr : &created.error(), acquisition ? nullptr : &acquisition.error()}) {
    if (e) return *e;
  }
  m.scene = *scene;
  m.seed = *seed;
  m.scene_file = *scene_file;
  m.created_utc = *created;
  m.acquisition = *acquisition;
  return {};
}

Status stations_of(const JsonFields& f, const json& j, const std::filesystem::path& dir, SessionManifest& m) {
  if (!f.has("stations")) return make_error(Errc::invalid_data, f.name("stations") + ": missing");
  const json& stations = j["stations"];
  if (!stations.is_array()) return make_error(Errc::invalid_data, f.name("stations") + ": expected a list");
  for (std::size_t i = 0; i < stations.size(); ++i) {
    const std::string ws = f.where() + ".stations[" + std::to_string(i) + "]";
    auto r = station_of(stations[i], ws, dir);
    if (!r) return std::move(r).error();
    if (std::any_of(m.stations.begin(), m.stations.end(), [&](const StationRecord& o) { return o.index == r->index; })) {
      return make_error(Errc::invalid_data, ws + ": station index " + std::to_string(r->index) + " appears twice");
    }
    m.stations.push_back(std::move(r).value());
  }
  return {};
}

Status plan_of(const JsonFields& f, const json& j, SessionManifest& m) {
  if (!f.has("plan")) return {};
  const json& plan = j["plan"];
  if (!plan.is_array()) return make_error(Errc::invalid_data, f.name("plan") + ": expected a list of [x, y] or [x, y, z]");
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const json& p = plan[k];
    const bool ok = p.is_array() && (p.size() == 2 || p.size() == 3) && std::all_of(p.begin(), p.end(), [](const json& c) { return c.is_number(); });
    if (!ok) return make_error(Errc::invalid_data, f.name("plan") + "[" + std::to_string(k) + "]: expected [x, y] or [x, y, z] in metres");
    m.plan.emplace_back(p[0].get<double>(), p[1].get<double>(), p.size() > 2 ? p[2].get<double>() : std::nan(""));
  }
  return {};
}

}  // namespace

Result<SessionManifest> read_session(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / kManifest;
  auto doc = read_json(path);
  if (!doc) return std::move(doc).error();
  const json& j = doc.value();
  auto f = JsonFields::of(j, path.string());
  if (!f) return std::move(f).error();
  SessionManifest m;
  if (Status s = header_of(*f, j, m); !s) return s.error();
  if (f->has("scanner")) {
    auto scanner = scanner_of(j["scanner"], f->where() + ".scanner");
    if (!scanner) return std::move(scanner).error();
    m.scanner = *scanner;
  }
  if (f->has("T_base_scanner")) {
    auto T = pose_from_json(j, "T_base_scanner", f->where());
    if (!T) return std::move(T).error();
    m.T_base_scanner = T.value();
  }
  if (Status s = stations_of(*f, j, dir, m); !s) return s.error();
  if (f->has("devices")) {
    if (!j["devices"].is_object()) return make_error(Errc::invalid_data, f->name("devices") + ": expected an object");
    for (const auto& [name, what] : j["devices"].items()) m.devices.emplace_back(name, what.is_string() ? what.get<std::string>() : what.dump());
  }
  if (Status s = plan_of(*f, j, m); !s) return s.error();
  return m;
}

}  // namespace tlsbim::acq
