#include "tlsbim/common/file_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace tlsbim {
namespace {

Error os_error(const std::filesystem::path& path, const char* what) {
  return make_error(Errc::io_error, path.string() + ": " + what + ": " + std::strerror(errno));
}

void fsync_directory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

Status write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  const std::filesystem::path tmp = temporary_name(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return os_error(tmp, "cannot create");
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      Error e = os_error(tmp, "write failed");
      ::close(fd);
      ::unlink(tmp.c_str());
      return e;
    }
    written += static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) {
    Error e = os_error(tmp, "close failed");
    ::unlink(tmp.c_str());
    return e;
  }
  return commit_file(tmp, path);
}

Result<std::uint64_t> open_input(const std::filesystem::path& path, std::ifstream& in) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return make_error(Errc::not_found, path.string() + ": cannot open (" + ec.message() + ")");
  in.open(path, std::ios::binary);
  if (!in) return make_error(Errc::io_error, path.string() + ": cannot open for reading");
  return static_cast<std::uint64_t>(size);
}

std::filesystem::path temporary_name(const std::filesystem::path& path) { return path.string() + ".tmp." + std::to_string(::getpid()); }

Status commit_file(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    Error e = os_error(tmp, "cannot reopen for fsync");
    ::unlink(tmp.c_str());
    return e;
  }
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced) {
    Error e = os_error(tmp, "fsync failed");
    ::unlink(tmp.c_str());
    return e;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    Error e = os_error(path, "rename failed");
    ::unlink(tmp.c_str());
    return e;
  }
  fsync_directory(path.parent_path());
  return {};
}

Status write_json(const std::filesystem::path& path, const nlohmann::json& doc) {
  return write_file_atomically(path, doc.dump(2) + "\n");
}

Result<std::string> read_text_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return make_error(Errc::invalid_argument, path.string() + ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(Errc::not_found, path.string() + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return make_error(Errc::io_error, path.string() + ": read failed");
  return ss.str();
}

Result<nlohmann::json> read_json(const std::filesystem::path& path) {
  auto text = read_text_file(path);
  if (!text) return std::move(text).error();
  try {
    return nlohmann::json::parse(text.value());
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number like 1e309
    return make_error(Errc::parse_error, path.string() + ": not valid JSON: " + e.what());
  }
}

Status ensure_directory(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return make_error(Errc::io_error, dir.string() + ": cannot create directory: " + ec.message());
  if (!std::filesystem::is_directory(dir)) return make_error(Errc::io_error, dir.string() + ": exists and is not a directory");
  return {};
}

}  // namespace tlsbim
