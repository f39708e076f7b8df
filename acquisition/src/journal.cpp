#include "tlsbim/acquisition/journal.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>

#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/json_fields.hpp"
#include "tlsbim/common/pose_json.hpp"
#include "tlsbim/acquisition/session.hpp"

namespace tlsbim::acq {
namespace {

using nlohmann::json;
constexpr Step kSteps[] = {Step::session_started, Step::drive_done,   Step::scan_done, Step::inventory_done, Step::localised,
                           Step::station_done,    Step::station_failed, Step::retry,   Step::paused,
                           Step::resumed,         Step::session_done};

std::optional<Step> step_of(const std::string& name) {
  for (Step s : kSteps) {
    if (name == step_name(s)) return s;
  }
  return std::nullopt;
}

Error os_error(const std::filesystem::path& file, const std::string& what) {
  return make_error(Errc::io_error, file.string() + ": " + what + ": " + std::strerror(errno));
}

Status write_all(int fd, const std::string& bytes, const std::filesystem::path& file) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return os_error(file, "cannot append to the journal");
    done += static_cast<std::size_t>(n);
  }
  return {};
}

// One journal line, every field checked: a wrong type is an error naming the line, never a throw.
Result<JournalEntry> entry_of(const JsonFields& f) {
  auto step_text = f.string("step");
  if (!step_text) return std::move(step_text).error();
  const auto step = step_of(*step_text);
  if (!step) return make_error(Errc::invalid_data, f.name("step") + ": unknown '" + printable(*step_text) + "'");
  auto station = f.integer_or("station", -1, -1, kMaxStationIndex);
  auto time_s = f.number_or("time_s", 0.0);
  auto count = f.integer_or("count", 0, 0, std::numeric_limits<long long>::max());
  auto detail = f.string_or("detail", "");
  if (!station) return std::move(station).error();
  if (!time_s) return std::move(time_s).error();
  if (!count) return std::move(count).error();
  if (!detail) return std::move(detail).error();
  JournalEntry e;
  e.step = *step;
  e.station = static_cast<int>(*station);
  e.time_s = *time_s;
  e.count = static_cast<std::size_t>(*count);
  e.detail = std::move(detail).value();
  if (f.has("T_world_base")) {
    auto T = pose_from_json(f.doc(), "T_world_base", f.where());
    if (!T) return std::move(T).error();
    e.T_world_base = T.value();
  }
  if (f.has("inclination_x_deg") || f.has("inclination_y_deg")) {
    auto x = f.number("inclination_x_deg");
    auto y = f.number("inclination_y_deg");
    if (!x) return std::move(x).error();
    if (!y) return std::move(y).error();
    e.inclination = Inclination{deg_to_rad(*x), deg_to_rad(*y)};
  }
  return e;
}

}  // namespace

const char* step_name(Step step) {
  switch (step) {
    case Step::session_started: return "session_started";
    case Step::drive_done: return "drive_done";
    case Step::scan_done: return "scan_done";
    case Step::inventory_done: return "inventory_done";
    case Step::localised: return "localised";
    case Step::station_done: return "station_done";
    case Step::station_failed: return "station_failed";
    case Step::retry: return "retry";
    case Step::paused: return "paused";
    case Step::resumed: return "resumed";
    case Step::session_done: return "session_done";
  }
  return "?";
}

Result<Journal> Journal::open(const std::filesystem::path& file) {
  std::vector<JournalEntry> entries;
  std::size_t good_bytes = 0;
  if (std::filesystem::exists(file)) {
    auto text = read_text_file(file);
    if (!text) return std::move(text).error();
    std::size_t line_no = 0, at = 0;
    const std::string& t = text.value();
    while (at < t.size()) {
      const std::size_t end = t.find('\n', at);
      ++line_no;
      if (end == std::string::npos) break;  // no newline: torn by a crash, dropped
      const std::string where = file.string() + ":" + std::to_string(line_no);
      json j;
      try {
        j = json::parse(t.begin() + static_cast<long>(at), t.begin() + static_cast<long>(end));
      } catch (const json::exception& e) {
        return make_error(Errc::parse_error, where + ": broken journal line (" + e.what() + ")");
      }
      auto fields = JsonFields::of(j, where, ": ");
      if (!fields) return std::move(fields).error();
      auto entry = entry_of(*fields);
      if (!entry) return std::move(entry).error();
      entries.push_back(std::move(entry).value());
      at = end + 1;
      good_bytes = at;
    }
  }
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return os_error(file, "cannot open the journal");
  if (::ftruncate(fd, static_cast<off_t>(good_bytes)) != 0) {
    const Error e = os_error(file, "cannot cut the torn last line");
    ::close(fd);
    return e;
  }
  return Journal(file, fd, std::move(entries));
}

Journal::Journal(Journal&& other) noexcept : file_(std::move(other.file_)), fd_(other.fd_), entries_(std::move(other.entries_)) {
  other.fd_ = -1;
}

Journal::~Journal() {
  if (fd_ >= 0) ::close(fd_);
}

Status Journal::append(const JournalEntry& e) {
  json j = {{"step", step_name(e.step)}, {"time_s", e.time_s}};
  if (e.station >= 0) j["station"] = e.station;
  if (e.count > 0) j["count"] = e.count;
  if (!e.detail.empty()) j["detail"] = e.detail;
  if (e.T_world_base) j["T_world_base"] = pose_to_json(*e.T_world_base);
  if (e.inclination) {
    j["inclination_x_deg"] = rad_to_deg(e.inclination->x_rad);
    j["inclination_y_deg"] = rad_to_deg(e.inclination->y_rad);
  }
  if (Status s = write_all(fd_, j.dump() + "\n", file_); !s) return s;
  if (::fsync(fd_) != 0) return os_error(file_, "cannot sync the journal");
  entries_.push_back(e);
  return {};
}

const JournalEntry* Journal::find(Step step, int station) const {
  for (auto it = entries_.rbegin(); it != entries_.rend(); ++it) {
    if (it->step == step && it->station == station) return &*it;
  }
  return nullptr;
}

Result<SessionLock> SessionLock::acquire(const std::filesystem::path& session_dir) {
  const auto file = session_dir / ".lock";
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return os_error(file, "cannot open the session lock");
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {};
    const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
    ::close(fd);
    return make_error(Errc::invalid_argument, session_dir.string() + ": another process (pid " +
                                                  (n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : std::string("?")) +
                                                  ") is writing this session; wait for it or stop it first");
  }
  const std::string me = std::to_string(::getpid());
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
    const Error e = os_error(file, "cannot write the session lock");
    ::close(fd);
    return e;
  }
  return SessionLock(fd);
}

SessionLock::~SessionLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock; the file stays (harmless, reused)
}

}  // namespace tlsbim::acq
