// File helpers: atomic writes (temporary name, fsync, rename) and JSON documents.
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>

#include "tlsbim/common/error.hpp"

namespace tlsbim {

// Writes `bytes` to `path` so that `path` is either absent/old or complete, never partial.
Status write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

// Completes an atomic write made under a temporary name: fsync `tmp`, rename it to `path`,
// fsync the directory. On failure `tmp` is removed.
Status commit_file(const std::filesystem::path& tmp, const std::filesystem::path& path);

// Opens `path` for binary reading into `in` and returns its size; the error names the file.
Result<std::uint64_t> open_input(const std::filesystem::path& path, std::ifstream& in);

// The temporary name such writes use: `path` + ".tmp." + the process id.
std::filesystem::path temporary_name(const std::filesystem::path& path);

Status write_json(const std::filesystem::path& path, const nlohmann::json& doc);
Result<nlohmann::json> read_json(const std::filesystem::path& path);

Result<std::string> read_text_file(const std::filesystem::path& path);

// Creates `dir` and its parents; a clear error when that fails.
Status ensure_directory(const std::filesystem::path& dir);

}  // namespace tlsbim
