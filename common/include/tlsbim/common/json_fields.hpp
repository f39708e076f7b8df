// Typed fields of JSON documents that come from outside (session.json, tags/*.json, the
// journal, poses.json): every reader checks presence, type and range, and its error names
// `where.key` and what was expected. No nlohmann::type_error reaches the operator, and a
// number that does not fit (1e300 as a station index) is refused instead of converted.
#pragma once

#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "tlsbim/common/error.hpp"

namespace tlsbim {

class JsonFields {
 public:
  // Fails unless `doc` is a JSON object; `where` is the file and element ("a.json: stations[2]"),
  // `separator` what joins it to a key in messages ("." for an element, ": " after "file:line").
  static Result<JsonFields> of(const nlohmann::json& doc, std::string where, std::string separator = ".");

  bool has(std::string_view key) const;
  const std::string& where() const { return where_; }
  const nlohmann::json& doc() const { return *doc_; }

  // Required fields: missing or of the wrong type is an error.
  Result<std::string> string(std::string_view key) const;
  Result<double> number(std::string_view key) const;  // finite
  Result<long long> integer(std::string_view key, long long min = std::numeric_limits<long long>::min(),
                            long long max = std::numeric_limits<long long>::max()) const;
  Result<bool> boolean(std::string_view key) const;

  // Optional fields: absent (or null) gives `fallback`; present and wrong is still an error.
  Result<std::string> string_or(std::string_view key, std::string fallback) const;
  Result<double> number_or(std::string_view key, double fallback) const;
  Result<long long> integer_or(std::string_view key, long long fallback, long long min = std::numeric_limits<long long>::min(),
                               long long max = std::numeric_limits<long long>::max()) const;

  // The element's own field name for messages: "file: stations[2].points".
  std::string name(std::string_view key) const;

 private:
  JsonFields(const nlohmann::json& doc, std::string where, std::string separator)
      : doc_(&doc), where_(std::move(where)), separator_(std::move(separator)) {}
  const nlohmann::json* present(std::string_view key) const;  // nullptr when absent or null

  const nlohmann::json* doc_;
  std::string where_;
  std::string separator_;
};

}  // namespace tlsbim
