#include "tlsbim/acquisition/odometry_anchor.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/json_fields.hpp"
#include "tlsbim/common/pose_json.hpp"

namespace tlsbim::acq {
namespace {

constexpr std::size_t kRecord = 512;

double travel_m(std::int32_t to, std::int32_t from) {  // modulo 2^32: survives a wrap
  return static_cast<double>(static_cast<std::int32_t>(static_cast<std::uint32_t>(to) - static_cast<std::uint32_t>(from))) / 1000.0;
}

}  // namespace

Pose advance(const OdometryAnchor& a, const dev::agx::Odometry& now, double track_width_m) {
  const double dl = travel_m(now.left_mm, a.odometer.left_mm), dr = travel_m(now.right_mm, a.odometer.right_mm);
  const double ds = 0.5 * (dl + dr), dyaw = (dr - dl) / track_width_m;
  const double yaw = yaw_of(a.T_world_base), mid = yaw + 0.5 * dyaw;
  const Eigen::Vector3d t = a.T_world_base.translation();
  return pose_from_xyz_yaw(t.x() + ds * std::cos(mid), t.y() + ds * std::sin(mid), t.z(), wrap_angle(yaw + dyaw));
}

AnchorFile::~AnchorFile() {
  if (fd_ >= 0) ::close(fd_);
}

std::optional<OdometryAnchor> AnchorFile::read() const {
  auto text = read_text_file(path_);
  if (!text) return std::nullopt;
  try {
    const auto j = nlohmann::json::parse(text.value());
    auto T = pose_from_json(j, "T_world_base", path_.string());
    if (!T) return std::nullopt;
    auto f = JsonFields::of(j, path_.string());
    if (!f) return std::nullopt;
    // Range-checked: a value outside int32 is a corrupt file, not a cast (1e300 would be UB).
    auto left = f->integer("left_mm", std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max());
    auto right = f->integer("right_mm", std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max());
    if (!left || !right) return std::nullopt;
    OdometryAnchor a;
    a.T_world_base = T.value();
    a.odometer.left_mm = static_cast<std::int32_t>(*left);
    a.odometer.right_mm = static_cast<std::int32_t>(*right);
    return a;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

Status AnchorFile::write(const OdometryAnchor& a) {
  if (fd_ < 0) {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) return make_error(Errc::io_error, path_.string() + ": cannot open: " + std::strerror(errno));
  }
  std::string text =
      nlohmann::json{{"T_world_base", pose_to_json(a.T_world_base)}, {"left_mm", a.odometer.left_mm}, {"right_mm", a.odometer.right_mm}}.dump();
  if (text.size() >= kRecord) return make_error(Errc::io_error, path_.string() + ": pose record too long");
  text.resize(kRecord - 1, ' ');
  text.push_back('\n');
  if (::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    return make_error(Errc::io_error, path_.string() + ": cannot write: " + std::strerror(errno));
  }
  return {};
}

}  // namespace tlsbim::acq
