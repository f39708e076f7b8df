// The one YAML reading helper (issue 15) for the scene files and the station configs: walks a
// mapping, reads typed and range-checked values, and reports the first problem as
// "FILE:LINE: path.key: why" — a misspelt key with the key it resembles, an unknown key with
// the keys that are known there. Inside a read a problem is thrown as YamlError; read_yaml()
// catches it (and yaml-cpp's own exceptions), so none escapes to the caller.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <functional>
#include <set>
#include <string>
#include <system_error>
#include <vector>

#include "tlsbim/common/error.hpp"

namespace tlsbim {

// The error code for each kind of problem (a scene has its own category, a config uses Errc).
struct YamlCodes {
  std::error_code syntax, unknown_key, missing_key, bad_value;
};
YamlCodes common_yaml_codes();  // Errc::parse_error for syntax, Errc::invalid_data for the rest

struct YamlError {
  std::error_code code;
  std::string message;
};

class YamlMap {
 public:
  YamlMap(std::string source, const YAML::Node& node, std::string path, const YamlCodes& codes);

  std::string path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  int line() const { return node_.Mark().line; }
  const std::string& source() const { return source_; }
  const YamlCodes& codes() const { return codes_; }

  YamlMap child(const char* key);
  YamlMap child_of(const YAML::Node& n, const std::string& p) const { return YamlMap(source_, n, p, codes_); }
  bool has(const char* key);
  YAML::Node node(const char* key);  // required

  double number(const char* key);
  double number(const char* key, double fallback) { return has(key) ? number(key) : fallback; }
  double positive(const char* key);
  double positive(const char* key, double fallback) { return has(key) ? positive(key) : fallback; }
  double non_negative(const char* key, double fallback);
  int integer(const char* key);
  long long integer(const char* key, long long min, long long max, long long fallback);
  std::string text(const char* key);
  std::string text(const char* key, const std::string& fallback) { return has(key) ? text(key) : fallback; }
  bool boolean(const char* key, bool fallback);
  std::vector<double> numbers(const char* key, std::size_t min_count, std::size_t max_count);
  Eigen::Vector2d vec2(const char* key);
  Eigen::Vector3d vec3(const char* key);

  // Reports the first key that was never asked for.
  void finish() const;

  [[noreturn]] void fail_at(const YAML::Node& n, std::error_code code, const std::string& path, const std::string& why) const;
  [[noreturn]] void fail(std::error_code code, const std::string& key, const std::string& why) const;
  double as_number(const YAML::Node& n, const std::string& p) const;
  std::vector<double> as_numbers(const YAML::Node& n, const std::string& p, std::size_t min_count, std::size_t max_count) const;
  static std::string fmt(double v);

 private:
  YAML::Node lookup(const char* key) const;  // const: yaml-cpp's non-const operator[] would insert the key

  std::string source_;
  YAML::Node node_;
  std::string path_;
  YamlCodes codes_;
  std::set<std::string> used_;   // keys present and read
  std::set<std::string> asked_;  // keys asked for, present or not: the known ones
};

// "FILE:LINE" (LINE 1-based), or FILE alone when the line is unknown (-1).
std::string yaml_where(const std::string& source, int line);

// Parses `text` as the YAML of `source` and hands its root to `read`; a syntax error, a
// YamlError or any yaml-cpp exception inside becomes the returned error.
Status read_yaml(const std::string& source, const std::string& text, const YamlCodes& codes,
                 const std::function<void(const YAML::Node& root)>& read);

}  // namespace tlsbim
