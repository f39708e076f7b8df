#include "tlsbim/common/json_fields.hpp"

#include <cmath>

namespace tlsbim {
namespace {

const char* type_name(const nlohmann::json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return "an integer";
  if (v.is_number_float()) return "a number";
  return v.type_name();
}

}  // namespace

Result<JsonFields> JsonFields::of(const nlohmann::json& doc, std::string where, std::string separator) {
  if (!doc.is_object()) return make_error(Errc::invalid_data, where + ": expected an object, found " + std::string(type_name(doc)));
  return JsonFields(doc, std::move(where), std::move(separator));
}

std::string JsonFields::name(std::string_view key) const { return where_ + separator_ + std::string(key); }

bool JsonFields::has(std::string_view key) const { return present(key) != nullptr; }

const nlohmann::json* JsonFields::present(std::string_view key) const {
  const auto it = doc_->find(key);
  return it == doc_->end() || it->is_null() ? nullptr : &*it;
}

Result<std::string> JsonFields::string(std::string_view key) const {
  const nlohmann::json* v = present(key);
  if (!v) return make_error(Errc::invalid_data, name(key) + ": missing (expected a string)");
  if (!v->is_string()) return make_error(Errc::invalid_data, name(key) + ": expected a string, found " + type_name(*v));
  return v->get<std::string>();
}

Result<double> JsonFields::number(std::string_view key) const {
  const nlohmann::json* v = present(key);
  if (!v) return make_error(Errc::invalid_data, name(key) + ": missing (expected a number)");
  if (!v->is_number()) return make_error(Errc::invalid_data, name(key) + ": expected a number, found " + type_name(*v));
  const double x = v->get<double>();
  if (!std::isfinite(x)) return make_error(Errc::invalid_data, name(key) + ": not a finite number");
  return x;
}

Result<long long> JsonFields::integer(std::string_view key, long long min, long long max) const {
  const nlohmann::json* v = present(key);
  if (!v) return make_error(Errc::invalid_data, name(key) + ": missing (expected an integer)");
  const std::string range = " in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  // Unsigned values above LLONG_MAX and every float are refused, never cast (a cast of 1e300 is UB).
  if (v->is_number_unsigned() && v->get<unsigned long long>() > static_cast<unsigned long long>(std::numeric_limits<long long>::max())) {
    return make_error(Errc::invalid_data, name(key) + ": " + v->dump() + " is not an integer" + range);
  }
  if (!v->is_number_integer()) return make_error(Errc::invalid_data, name(key) + ": expected an integer" + range + ", found " + type_name(*v));
  const long long x = v->get<long long>();
  if (x < min || x > max) return make_error(Errc::invalid_data, name(key) + ": " + std::to_string(x) + " is not" + range);
  return x;
}

Result<bool> JsonFields::boolean(std::string_view key) const {
  const nlohmann::json* v = present(key);
  if (!v) return make_error(Errc::invalid_data, name(key) + ": missing (expected true or false)");
  if (!v->is_boolean()) return make_error(Errc::invalid_data, name(key) + ": expected true or false, found " + type_name(*v));
  return v->get<bool>();
}

Result<std::string> JsonFields::string_or(std::string_view key, std::string fallback) const {
  return has(key) ? string(key) : Result<std::string>(std::move(fallback));
}

Result<double> JsonFields::number_or(std::string_view key, double fallback) const { return has(key) ? number(key) : Result<double>(fallback); }

Result<long long> JsonFields::integer_or(std::string_view key, long long fallback, long long min, long long max) const {
  return has(key) ? integer(key, min, max) : Result<long long>(fallback);
}

}  // namespace tlsbim
