#include "tlsbim/common/pose_json.hpp"

#include <cmath>

namespace tlsbim {

nlohmann::json pose_to_json(const Pose& T) { return to_row_major(T); }

Result<Pose> pose_from_json(const nlohmann::json& doc, const std::string& key, const std::string& where) {
  if (!doc.is_object() || !doc.contains(key)) return make_error(Errc::invalid_data, where + ": missing '" + key + "'");
  const auto& m = doc.at(key);
  if (!m.is_array() || m.size() != 16) return make_error(Errc::invalid_data, where + "." + key + ": expected 16 numbers (row-major 4x4)");
  std::array<double, 16> values{};
  for (std::size_t i = 0; i < 16; ++i) {
    if (!m[i].is_number() || !std::isfinite(m[i].get<double>())) {
      return make_error(Errc::invalid_data, where + "." + key + "[" + std::to_string(i) + "]: not a finite number");
    }
    values[i] = m[i].get<double>();
  }
  const Pose T = from_row_major(values);
  const double orthonormality = (T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm();
  if (orthonormality > 1e-6 || std::abs(values[12]) + std::abs(values[13]) + std::abs(values[14]) > 1e-9 ||
      std::abs(values[15] - 1.0) > 1e-9) {
    return make_error(Errc::invalid_data, where + "." + key + ": not a rigid transform");
  }
  return T;
}

}  // namespace tlsbim
