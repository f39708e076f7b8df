#include "tlsbim/acquisition/station_config.hpp"

#include <cmath>
#include <limits>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/yaml_map.hpp"
#include "tlsbim/devices/tls/register_map.hpp"

namespace tlsbim::acq {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

// Each section reads the keys it knows; finish() reports any other as "unknown key (known: ...)".

milliseconds seconds_ms(double s) { return milliseconds(static_cast<long>(std::llround(s * 1000.0))); }

void read_duration(YamlMap& m, const char* key, milliseconds& target) {
  if (m.has(key)) target = seconds_ms(m.positive(key));
}

Eigen::Vector3d station_at(const YamlMap& m, const YAML::Node& n, const std::string& path) {
  if (!n.IsSequence() || n.size() < 2 || n.size() > 3) m.fail_at(n, m.codes().bad_value, path, "expected [x, y] or [x, y, yaw_deg]");
  const std::vector<double> v = m.as_numbers(n, path, 2, 3);
  return {v[0], v[1], v.size() > 2 ? v[2] : std::nan("")};
}

void read_robot(YamlMap r, RobotEndpoint& robot) {
  robot.can_bus = r.text("can_bus", robot.can_bus);
  robot.can_interface = r.text("can_interface", robot.can_interface);
  robot.time_scale = r.positive("time_scale", robot.time_scale);
  r.finish();
}

void read_rfid(YamlMap r, RfidEndpoint& rfid) {
  rfid.serial = r.text("pty", rfid.serial);
  rfid.serial = r.text("serial", rfid.serial);
  if (r.has("tcp")) {
    YamlMap t = r.child("tcp");
    rfid.tcp_host = t.text("host", "127.0.0.1");
    rfid.tcp_port = static_cast<std::uint16_t>(t.integer("port", 1, 65535, 0));
    if (rfid.tcp_port == 0) t.node("port");  // required: names the missing key
    t.finish();
  }
  rfid.usb = r.boolean("usb", rfid.usb);
  rfid.baud = static_cast<int>(r.integer("baud", 50, 4000000, rfid.baud));
  r.finish();
}

void read_tls(YamlMap t, TlsEndpoint& tls) {
  if (t.has("modbus")) {
    YamlMap m = t.child("modbus");
    tls.host = m.text("host", tls.host);
    tls.modbus_port = static_cast<std::uint16_t>(m.integer("port", 1, 65535, 0));
    if (tls.modbus_port == 0) m.node("port");
    m.finish();
  }
  (void)t.has("data");  // informative: the driver reads the data port from the unit's registers
  t.finish();
}

void read_scanner(YamlMap s, std::optional<ScannerProgram>& scanner) {
  ScannerProgram p = scanner.value_or(ScannerProgram{});
  p.horizontal_step_deg = s.positive("horizontal_step_deg", p.horizontal_step_deg);
  p.vertical_step_deg = s.positive("vertical_step_deg", p.vertical_step_deg);
  p.max_range_m = s.positive("max_range", p.max_range_m);
  if (s.has("vertical_fov_deg")) {
    const std::vector<double> fov = s.numbers("vertical_fov_deg", 2, 2);
    if (!(fov[0] < fov[1]) || fov[0] < -90.0 || fov[1] > 90.0) s.fail(s.codes().bad_value, "vertical_fov_deg", "needs -90 <= min < max <= 90");
    p.vertical_fov_min_deg = fov[0];
    p.vertical_fov_max_deg = fov[1];
  }
  s.finish();
  scanner = p;
}

Pose read_rigid(YamlMap& top, const char* key) {
  const std::vector<double> v = top.as_numbers(top.node(key), key, 16, 16);
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = v[static_cast<std::size_t>(i)];
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || std::abs(R.determinant() - 1.0) > 1e-6 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    top.fail(top.codes().bad_value, key, "not a rigid transform");
  }
  return Pose(m);
}

std::vector<Eigen::Vector3d> read_plan(YamlMap& top) {
  const YAML::Node p = top.node("plan");
  if (!p.IsSequence() || p.size() == 0) top.fail(top.codes().bad_value, "plan", "expected a non-empty list of stations [x, y(, yaw_deg)]");
  std::vector<Eigen::Vector3d> plan;
  for (std::size_t i = 0; i < p.size(); ++i) plan.push_back(station_at(top, p[i], "plan[" + std::to_string(i) + "]"));
  return plan;
}

void read_retries(YamlMap r, RetryPolicy& retries) {
  retries.attempts = static_cast<int>(r.integer("attempts", 1, 100, retries.attempts));
  read_duration(r, "backoff_initial_s", retries.backoff.initial);
  read_duration(r, "backoff_max_s", retries.backoff.max);
  r.finish();
}

void read_timeouts(YamlMap t, StationTimeouts& timeouts) {
  read_duration(t, "drive_s", timeouts.drive);
  read_duration(t, "settle_s", timeouts.settle);
  read_duration(t, "scan_s", timeouts.scan);
  read_duration(t, "estop_wait_s", timeouts.estop_wait);
  t.finish();
}

void read_inventory(YamlMap i, StationConfig& c) {
  c.inventory_rounds_min = static_cast<int>(i.integer("rounds_min", 1, 1000, c.inventory_rounds_min));
  read_duration(i, "period_s", c.inventory_period);
  i.finish();
}

void read_speed(YamlMap s, StationConfig& c) {
  c.max_linear_speed = s.positive("linear_mps", c.max_linear_speed);
  c.max_angular_speed = s.positive("angular_radps", c.max_angular_speed);
  s.finish();
}

// The keys of one file over `c` (what its include gave).
void apply(YamlMap& top, const fs::path& file, StationConfig& c) {
  c.scene = top.text("scene", c.scene);
  if (top.has("scene_file")) {
    const fs::path f = top.text("scene_file");
    c.scene_file = f.is_absolute() ? f.string() : (file.parent_path() / f).string();
  }
  c.seed = static_cast<std::uint64_t>(top.integer("seed", 0, std::numeric_limits<long long>::max(), static_cast<long long>(c.seed)));
  if (top.has("robot")) read_robot(top.child("robot"), c.robot);
  if (top.has("rfid")) read_rfid(top.child("rfid"), c.rfid);
  if (top.has("tls")) read_tls(top.child("tls"), c.tls);
  if (top.has("scanner")) read_scanner(top.child("scanner"), c.scanner);
  if (top.has("T_base_scanner")) c.T_base_scanner = read_rigid(top, "T_base_scanner");
  if (top.has("start")) {
    Eigen::Vector3d p = station_at(top, top.node("start"), "start");
    if (!std::isfinite(p.z())) p.z() = 0.0;
    c.start = p;
  }
  if (top.has("plan")) c.plan = read_plan(top);
  if (top.has("retries")) read_retries(top.child("retries"), c.retries);
  if (top.has("timeouts")) read_timeouts(top.child("timeouts"), c.timeouts);
  if (top.has("inventory")) read_inventory(top.child("inventory"), c);
  if (top.has("speed")) read_speed(top.child("speed"), c);
  c.localise = top.boolean("localise", c.localise);
  top.finish();
}

Result<StationConfig> load(const fs::path& file, int depth);

// The file's include (loaded first, underneath), then its own keys.
void read_config(const YAML::Node& root, const fs::path& file, int depth, StationConfig& config) {
  YamlMap top(file.string(), root, "", common_yaml_codes());
  if (top.has("include")) {
    const fs::path name = top.text("include");
    auto base = load(name.is_absolute() ? name : file.parent_path() / name, depth + 1);
    if (!base && base.error().code == make_error_code(Errc::not_found)) {
      top.fail(make_error_code(Errc::not_found), "include", base.error().message);
    }
    if (!base) throw YamlError{base.error().code, base.error().message};
    config = std::move(base).value();
  }
  apply(top, file, config);
}

Result<StationConfig> load(const fs::path& file, int depth) {
  if (depth > 4) return make_error(Errc::invalid_data, file.string() + ": include: nested more than 4 deep (a cycle?)");
  std::error_code ec;
  if (fs::is_directory(file, ec)) return make_error(Errc::not_found, file.string() + ": is a directory, not a station config");
  if (!fs::exists(file, ec)) return make_error(Errc::not_found, file.string() + ": cannot open the station config");
  auto text = read_text_file(file);
  if (!text) return make_error(Errc::io_error, file.string() + ": cannot read the station config: " + text.error().message);
  StationConfig config;
  bool empty = false;
  const Status read = read_yaml(file.string(), *text, common_yaml_codes(), [&](const YAML::Node& root) {
    empty = !root || root.IsNull();
    if (!empty) read_config(root, file, depth, config);
  });
  if (!read) return read.error();
  if (empty) return make_error(Errc::invalid_data, file.string() + ": the station config is empty");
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
