#include "tlsbim/common/yaml_map.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace tlsbim {
namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

YamlCodes common_yaml_codes() {
  const std::error_code data = make_error_code(Errc::invalid_data);
  return {make_error_code(Errc::parse_error), data, data, data};
}

std::string yaml_where(const std::string& source, int line) {
  return line >= 0 ? source + ":" + std::to_string(line + 1) : source;
}

YamlMap::YamlMap(std::string source, const YAML::Node& node, std::string path, const YamlCodes& codes)
    : source_(std::move(source)), node_(node), path_(std::move(path)), codes_(codes) {
  if (!node_.IsMap()) fail_at(node_, codes_.bad_value, path_, "expected a mapping of keys");
}

YamlMap YamlMap::child(const char* key) { return YamlMap(source_, node(key), path(key), codes_); }

YAML::Node YamlMap::lookup(const char* key) const {
  const YAML::Node& n = node_;
  return n[key];
}

bool YamlMap::has(const char* key) {
  asked_.insert(key);
  if (!lookup(key)) return false;
  used_.insert(key);
  return true;
}

YAML::Node YamlMap::node(const char* key) {
  if (!has(key)) {
    // A misspelt key is the likelier story than a forgotten one: say so.
    for (const auto& kv : node_) {
      const std::string present = kv.first.IsScalar() ? kv.first.Scalar() : std::string();
      if (!used_.count(present) && edit_distance(present, key) <= 2) {
        fail_at(kv.first, codes_.unknown_key, path(present), std::string("unknown key (did you mean '") + key + "'?)");
      }
    }
    fail_at(node_, codes_.missing_key, path(key), "required key is missing");
  }
  return lookup(key);
}

double YamlMap::number(const char* key) { return as_number(node(key), path(key)); }

double YamlMap::positive(const char* key) {
  const double v = number(key);
  if (!(v > 0)) fail(codes_.bad_value, key, "must be positive (got " + fmt(v) + ")");
  return v;
}

double YamlMap::non_negative(const char* key, double fallback) {
  const double v = number(key, fallback);
  if (v < 0) fail(codes_.bad_value, key, "must not be negative (got " + fmt(v) + ")");
  return v;
}

int YamlMap::integer(const char* key) {
  const YAML::Node n = node(key);
  try {
    return n.as<int>();
  } catch (const YAML::Exception&) {
    fail_at(n, codes_.bad_value, path(key), "expected an integer");
  }
}

long long YamlMap::integer(const char* key, long long min, long long max, long long fallback) {
  if (!has(key)) return fallback;
  const YAML::Node n = lookup(key);
  long long v = 0;
  try {
    v = n.as<long long>();
  } catch (const YAML::Exception&) {
    fail_at(n, codes_.bad_value, path(key), "expected an integer in " + std::to_string(min) + ".." + std::to_string(max));
  }
  if (v < min || v > max) {
    fail_at(n, codes_.bad_value, path(key), "must be " + std::to_string(min) + ".." + std::to_string(max) + ", not " + std::to_string(v));
  }
  return v;
}

std::string YamlMap::text(const char* key) {
  const YAML::Node n = node(key);
  if (!n.IsScalar()) fail_at(n, codes_.bad_value, path(key), "expected a text value");
  return n.Scalar();
}

bool YamlMap::boolean(const char* key, bool fallback) {
  if (!has(key)) return fallback;
  const YAML::Node n = lookup(key);
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail_at(n, codes_.bad_value, path(key), "expected true or false");
  }
}

std::vector<double> YamlMap::numbers(const char* key, std::size_t min_count, std::size_t max_count) {
  return as_numbers(node(key), path(key), min_count, max_count);
}

Eigen::Vector2d YamlMap::vec2(const char* key) {
  const auto v = numbers(key, 2, 2);
  return {v[0], v[1]};
}

Eigen::Vector3d YamlMap::vec3(const char* key) {
  const auto v = numbers(key, 3, 3);
  return {v[0], v[1], v[2]};
}

void YamlMap::finish() const {
  for (const auto& kv : node_) {
    if (!kv.first.IsScalar()) fail_at(kv.first, codes_.bad_value, path_, "a key must be a plain word, not a list or mapping");
    const std::string key = kv.first.Scalar();
    if (used_.count(key)) continue;
    std::string known;
    for (const auto& k : asked_) known += (known.empty() ? "" : ", ") + k;
    fail_at(kv.first, codes_.unknown_key, path(key), known.empty() ? "unknown key" : "unknown key (known: " + known + ")");
  }
}

void YamlMap::fail_at(const YAML::Node& n, std::error_code code, const std::string& p, const std::string& why) const {
  const int l = n.IsDefined() ? n.Mark().line : node_.Mark().line;
  throw YamlError{code, yaml_where(source_, l) + ": " + p + ": " + why};
}

void YamlMap::fail(std::error_code code, const std::string& key, const std::string& why) const {
  fail_at(lookup(key.c_str()), code, path(key), why);
}

double YamlMap::as_number(const YAML::Node& n, const std::string& p) const {
  if (!n.IsScalar()) fail_at(n, codes_.bad_value, p, "expected a number");
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail_at(n, codes_.bad_value, p, "expected a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(v)) fail_at(n, codes_.bad_value, p, "expected a finite number");
  return v;
}

std::vector<double> YamlMap::as_numbers(const YAML::Node& n, const std::string& p, std::size_t min_count, std::size_t max_count) const {
  if (!n.IsSequence()) fail_at(n, codes_.bad_value, p, "expected a list of numbers");
  if (n.size() < min_count || n.size() > max_count) {
    const std::string want =
        min_count == max_count ? std::to_string(min_count) : std::to_string(min_count) + " to " + std::to_string(max_count);
    fail_at(n, codes_.bad_value, p, "expected " + want + " numbers, got " + std::to_string(n.size()));
  }
  std::vector<double> v;
  for (std::size_t i = 0; i < n.size(); ++i) v.push_back(as_number(n[i], p + "[" + std::to_string(i) + "]"));
  return v;
}

std::string YamlMap::fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

Status read_yaml(const std::string& source, const std::string& text, const YamlCodes& codes,
                 const std::function<void(const YAML::Node& root)>& read) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    return Error{codes.syntax, yaml_where(source, e.mark.line) + ": not valid YAML: " + e.msg};
  } catch (const YAML::Exception& e) {
    return Error{codes.syntax, source + ": not valid YAML: " + e.msg};
  }
  try {
    read(root);
  } catch (const YamlError& e) {
    return Error{e.code, e.message};
  } catch (const YAML::Exception& e) {
    return Error{codes.bad_value, yaml_where(source, e.mark.line) + ": " + e.msg};
  }
  return {};
}

}  // namespace tlsbim
