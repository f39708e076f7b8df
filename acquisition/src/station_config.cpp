#include "tlsbim/acquisition/station_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

#include "tlsbim/devices/tls/register_map.hpp"

namespace tlsbim::acq {
namespace {

namespace fs = std::filesystem;

// Errors name "FILE:LINE: key: reason" like the scene loader's.
struct Reader {
  const fs::path& file;
  Error error(const YAML::Node& n, const std::string& key, const std::string& why) const {
    const int line = n.Mark().line >= 0 ? n.Mark().line + 1 : 0;
    return make_error(Errc::invalid_data, file.string() + ":" + std::to_string(line) + ": " + key + ": " + why);
  }
  std::optional<Error> only(const YAML::Node& map, const std::string& where, const std::set<std::string>& keys) const {
    if (!map.IsMap()) return error(map, where, "expected a mapping");
    for (const auto& kv : map) {
      if (!kv.first.IsScalar()) return error(kv.first, where, "a key must be a plain word, not a list or mapping");
      const auto k = kv.first.Scalar();
      if (!keys.count(k)) {
        std::string list;
        for (const auto& known : keys) list += (list.empty() ? "" : ", ") + known;
        return error(kv.first, where.empty() ? k : where + "." + k, "unknown key (known: " + list + ")");
      }
    }
    return std::nullopt;
  }
  template <class T>
  Result<T> get(const YAML::Node& n, const std::string& key) const {
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      return error(n, key, "expected a " + std::string(std::is_same_v<T, std::string> ? "string" : "number"));
    }
  }
  Result<double> positive(const YAML::Node& n, const std::string& key) const {
    auto v = get<double>(n, key);
    if (!v) return v;
    if (!(v.value() > 0.0) || !std::isfinite(v.value())) return error(n, key, "must be a positive number");
    return v;
  }
  Result<std::uint16_t> port(const YAML::Node& n, const std::string& key) const {
    auto v = get<long>(n, key);
    if (!v) return std::move(v).error();
    if (v.value() < 1 || v.value() > 65535) return error(n, key, "a TCP port is 1..65535, not " + std::to_string(v.value()));
    return static_cast<std::uint16_t>(v.value());
  }
  Result<Eigen::Vector3d> station(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() < 2 || n.size() > 3) return error(n, key, "expected [x, y] or [x, y, yaw_deg]");
    Eigen::Vector3d p(0.0, 0.0, std::nan(""));
    for (std::size_t i = 0; i < n.size(); ++i) {
      auto v = get<double>(n[i], key);
      if (!v) return std::move(v).error();
      if (!std::isfinite(v.value())) return error(n[i], key, "not a finite number");
      p[static_cast<int>(i)] = v.value();
    }
    return p;
  }
};

#define TRY_SET(target, expr)                 \
  do {                                        \
    auto r_ = (expr);                         \
    if (!r_) return std::move(r_).error();    \
    target = std::move(r_).value();           \
  } while (0)

std::chrono::milliseconds seconds_ms(double s) { return std::chrono::milliseconds(static_cast<long>(std::llround(s * 1000.0))); }

Status apply(const YAML::Node& root, const Reader& in, StationConfig& c) {
  if (auto e = in.only(root, "", {"include", "scene", "scene_file", "seed", "robot", "rfid", "tls", "scanner", "T_base_scanner",
                                  "start", "plan", "retries", "timeouts", "inventory", "speed", "localise"})) {
    return *e;
  }
  if (root["scene"]) TRY_SET(c.scene, in.get<std::string>(root["scene"], "scene"));
  if (root["scene_file"]) {
    std::string f;
    TRY_SET(f, in.get<std::string>(root["scene_file"], "scene_file"));
    c.scene_file = fs::path(f).is_absolute() ? f : (in.file.parent_path() / f).string();
  }
  if (root["seed"]) TRY_SET(c.seed, in.get<std::uint64_t>(root["seed"], "seed"));
  if (const auto r = root["robot"]) {
    if (auto e = in.only(r, "robot", {"can_bus", "can_interface", "time_scale"})) return *e;
    if (r["can_bus"]) TRY_SET(c.robot.can_bus, in.get<std::string>(r["can_bus"], "robot.can_bus"));
    if (r["can_interface"]) TRY_SET(c.robot.can_interface, in.get<std::string>(r["can_interface"], "robot.can_interface"));
    if (r["time_scale"]) TRY_SET(c.robot.time_scale, in.positive(r["time_scale"], "robot.time_scale"));
  }
  if (const auto r = root["rfid"]) {
    if (auto e = in.only(r, "rfid", {"pty", "serial", "tcp", "usb", "baud"})) return *e;
    if (r["pty"]) TRY_SET(c.rfid.serial, in.get<std::string>(r["pty"], "rfid.pty"));
    if (r["serial"]) TRY_SET(c.rfid.serial, in.get<std::string>(r["serial"], "rfid.serial"));
    if (const auto t = r["tcp"]) {
      if (auto e = in.only(t, "rfid.tcp", {"host", "port"})) return *e;
      if (t["host"]) TRY_SET(c.rfid.tcp_host, in.get<std::string>(t["host"], "rfid.tcp.host"));
      else c.rfid.tcp_host = "127.0.0.1";
      if (!t["port"]) return in.error(t, "rfid.tcp", "needs a port");
      TRY_SET(c.rfid.tcp_port, in.port(t["port"], "rfid.tcp.port"));
    }
    if (r["usb"]) TRY_SET(c.rfid.usb, in.get<bool>(r["usb"], "rfid.usb"));
    if (r["baud"]) TRY_SET(c.rfid.baud, in.get<int>(r["baud"], "rfid.baud"));
  }
  if (const auto t = root["tls"]) {
    if (auto e = in.only(t, "tls", {"modbus", "data"})) return *e;
    if (const auto m = t["modbus"]) {
      if (auto e = in.only(m, "tls.modbus", {"host", "port"})) return *e;
      if (m["host"]) TRY_SET(c.tls.host, in.get<std::string>(m["host"], "tls.modbus.host"));
      if (!m["port"]) return in.error(m, "tls.modbus", "needs a port");
      TRY_SET(c.tls.modbus_port, in.port(m["port"], "tls.modbus.port"));
    }
    // tls.data is informative: the driver reads the data port from the unit's registers.
  }
  if (const auto s = root["scanner"]) {
    if (auto e = in.only(s, "scanner", {"horizontal_step_deg", "vertical_step_deg", "vertical_fov_deg", "max_range"})) return *e;
    ScannerProgram p = c.scanner.value_or(ScannerProgram{});
    if (s["horizontal_step_deg"]) TRY_SET(p.horizontal_step_deg, in.positive(s["horizontal_step_deg"], "scanner.horizontal_step_deg"));
    if (s["vertical_step_deg"]) TRY_SET(p.vertical_step_deg, in.positive(s["vertical_step_deg"], "scanner.vertical_step_deg"));
    if (s["max_range"]) TRY_SET(p.max_range_m, in.positive(s["max_range"], "scanner.max_range"));
    if (const auto f = s["vertical_fov_deg"]) {
      if (!f.IsSequence() || f.size() != 2) return in.error(f, "scanner.vertical_fov_deg", "expected [min, max]");
      TRY_SET(p.vertical_fov_min_deg, in.get<double>(f[0], "scanner.vertical_fov_deg"));
      TRY_SET(p.vertical_fov_max_deg, in.get<double>(f[1], "scanner.vertical_fov_deg"));
      if (!(p.vertical_fov_min_deg < p.vertical_fov_max_deg) || p.vertical_fov_min_deg < -90.0 || p.vertical_fov_max_deg > 90.0) {
        return in.error(f, "scanner.vertical_fov_deg", "needs -90 <= min < max <= 90");
      }
    }
    c.scanner = p;
  }
  if (const auto t = root["T_base_scanner"]) {
    if (!t.IsSequence() || t.size() != 16) return in.error(t, "T_base_scanner", "expected 16 numbers (row-major 4x4)");
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) TRY_SET(m(i / 4, i % 4), in.get<double>(t[static_cast<std::size_t>(i)], "T_base_scanner"));
    const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || std::abs(R.determinant() - 1.0) > 1e-6 ||
        (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
      return in.error(t, "T_base_scanner", "not a rigid transform");
    }
    c.T_base_scanner = Pose(m);
  }
  if (const auto s = root["start"]) {
    Eigen::Vector3d p;
    TRY_SET(p, in.station(s, "start"));
    if (!std::isfinite(p.z())) p.z() = 0.0;
    c.start = p;
  }
  if (const auto p = root["plan"]) {
    if (!p.IsSequence() || p.size() == 0) return in.error(p, "plan", "expected a non-empty list of stations [x, y(, yaw_deg)]");
    c.plan.clear();
    for (std::size_t i = 0; i < p.size(); ++i) {
      Eigen::Vector3d s;
      TRY_SET(s, in.station(p[i], "plan[" + std::to_string(i) + "]"));
      c.plan.push_back(s);
    }
  }
  if (const auto r = root["retries"]) {
    if (auto e = in.only(r, "retries", {"attempts", "backoff_initial_s", "backoff_max_s"})) return *e;
    if (r["attempts"]) {
      TRY_SET(c.retries.attempts, in.get<int>(r["attempts"], "retries.attempts"));
      if (c.retries.attempts < 1 || c.retries.attempts > 100) return in.error(r["attempts"], "retries.attempts", "must be 1..100");
    }
    double v = 0;
    if (r["backoff_initial_s"]) { TRY_SET(v, in.positive(r["backoff_initial_s"], "retries.backoff_initial_s")); c.retries.backoff.initial = seconds_ms(v); }
    if (r["backoff_max_s"]) { TRY_SET(v, in.positive(r["backoff_max_s"], "retries.backoff_max_s")); c.retries.backoff.max = seconds_ms(v); }
  }
  if (const auto t = root["timeouts"]) {
    if (auto e = in.only(t, "timeouts", {"drive_s", "settle_s", "scan_s", "estop_wait_s"})) return *e;
    double v = 0;
    if (t["drive_s"]) { TRY_SET(v, in.positive(t["drive_s"], "timeouts.drive_s")); c.timeouts.drive = seconds_ms(v); }
    if (t["settle_s"]) { TRY_SET(v, in.positive(t["settle_s"], "timeouts.settle_s")); c.timeouts.settle = seconds_ms(v); }
    if (t["scan_s"]) { TRY_SET(v, in.positive(t["scan_s"], "timeouts.scan_s")); c.timeouts.scan = seconds_ms(v); }
    if (t["estop_wait_s"]) { TRY_SET(v, in.positive(t["estop_wait_s"], "timeouts.estop_wait_s")); c.timeouts.estop_wait = seconds_ms(v); }
  }
  if (const auto i = root["inventory"]) {
    if (auto e = in.only(i, "inventory", {"rounds_min", "period_s"})) return *e;
    if (i["rounds_min"]) {
      TRY_SET(c.inventory_rounds_min, in.get<int>(i["rounds_min"], "inventory.rounds_min"));
      if (c.inventory_rounds_min < 1) return in.error(i["rounds_min"], "inventory.rounds_min", "must be at least 1");
    }
    double v = 0;
    if (i["period_s"]) { TRY_SET(v, in.positive(i["period_s"], "inventory.period_s")); c.inventory_period = seconds_ms(v); }
  }
  if (root["localise"]) TRY_SET(c.localise, in.get<bool>(root["localise"], "localise"));
  if (const auto s = root["speed"]) {
    if (auto e = in.only(s, "speed", {"linear_mps", "angular_radps"})) return *e;
    if (s["linear_mps"]) TRY_SET(c.max_linear_speed, in.positive(s["linear_mps"], "speed.linear_mps"));
    if (s["angular_radps"]) TRY_SET(c.max_angular_speed, in.positive(s["angular_radps"], "speed.angular_radps"));
  }
  return {};
}

Result<StationConfig> load(const fs::path& file, int depth) {
  if (depth > 4) return make_error(Errc::invalid_data, file.string() + ": include: nested more than 4 deep (a cycle?)");
  YAML::Node root;
  std::error_code ec;
  if (fs::is_directory(file, ec)) return make_error(Errc::not_found, file.string() + ": is a directory, not a station config");
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    return make_error(Errc::not_found, file.string() + ": cannot open the station config");
  } catch (const YAML::ParserException& e) {
    return make_error(Errc::parse_error, file.string() + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  } catch (const std::exception& e) {  // the stream's own failures (a read error, a special file)
    return make_error(Errc::io_error, file.string() + ": cannot read the station config: " + e.what());
  }
  if (!root || root.IsNull()) return make_error(Errc::invalid_data, file.string() + ": the station config is empty");
  const Reader in{file};
  StationConfig config;
  if (root.IsMap() && root["include"]) {
    auto name = in.get<std::string>(root["include"], "include");
    if (!name) return std::move(name).error();
    const fs::path inc = fs::path(name.value()).is_absolute() ? fs::path(name.value()) : file.parent_path() / name.value();
    auto base = load(inc, depth + 1);
    if (!base && base.error().code == make_error_code(Errc::not_found)) return in.error(root["include"], "include", base.error().message);
    if (!base) return base;
    config = std::move(base).value();
  }
  if (Status s = apply(root, in, config); !s) return s.error();
  config.file = file;
  return config;
}

}  // namespace

Result<StationConfig> load_station_config(const fs::path& file) { return load(file, 0); }

std::optional<Error> check_complete(const StationConfig& c) {
  std::vector<std::string> missing;
  if (c.robot.can_bus.empty() && c.robot.can_interface.empty()) missing.push_back("robot.can_bus or robot.can_interface");
  if (c.rfid.serial.empty() && c.rfid.tcp_port == 0 && !c.rfid.usb) missing.push_back("rfid.pty/serial, rfid.tcp or rfid.usb");
  if (c.tls.modbus_port == 0) missing.push_back("tls.modbus.port");
  if (c.plan.empty()) missing.push_back("plan (or a scene_file whose stations give it)");
  if (!c.scanner) missing.push_back("scanner (or a scene_file)");
  if (!c.T_base_scanner) missing.push_back("T_base_scanner (or a scene_file)");
  if (missing.empty()) {
    // A program the unit cannot run fails every station: refuse it before the base moves.
    if (Status p = dev::tls::reg::validate_program(*c.scanner); !p) {
      return make_error(Errc::invalid_data, c.file.string() + ": scanner: " + p.error().message);
    }
    return std::nullopt;
  }
  std::string list;
  for (const auto& m : missing) list += (list.empty() ? "" : "; ") + m;
  return make_error(Errc::invalid_data, c.file.string() + ": the station config lacks " + list);
}

}  // namespace tlsbim::acq
