// The session journal, SESSION/journal.jsonl (docs/session-format.md): one JSON object per
// finished step, appended and fsynced before the next step starts. A crash can tear only the
// last line, which open() drops, so the journal always ends at a finished step. Resume reads
// it to continue at the first unfinished step.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/pose.hpp"

namespace tlsbim::acq {

enum class Step {
  session_started,  // a process took the session (first run or resume)
  drive_done,       // the robot stands still at the station; T_world_base is its odometry pose
  scan_done,        // scans/NNN.pcd is complete; count = points
  inventory_done,   // tags/NNN.json is complete; count = tag reads
  localised,        // the scan placed the base: T_world_base, the corrected pose odometry continues from
  station_done,     // session.json lists the station
  station_failed,   // retries exhausted; detail = why
  retry,            // a step failed and is tried again; detail = step and why
  paused,           // e-stop engaged; detail = why
  resumed,          // e-stop cleared
  session_done,     // every station done or failed
};

struct JournalEntry {
  Step step = Step::session_started;
  int station = -1;
  double time_s = 0.0;      // seconds since the session was created (on the session's clock)
  std::size_t count = 0;
  std::string detail;
  std::optional<Pose> T_world_base;  // drive_done
  std::optional<Inclination> inclination;  // scan_done: the unit's compensator reading, when it has one
};

const char* step_name(Step step);

class Journal {
 public:
  // Opens (creating) the journal and reads what it holds; a torn last line is cut off.
  static Result<Journal> open(const std::filesystem::path& file);
  Journal(Journal&& other) noexcept;
  Journal& operator=(Journal&&) = delete;
  ~Journal();

  // Appends one line and fsyncs it; the entry counts as finished only after this returns.
  Status append(const JournalEntry& entry);

  const std::vector<JournalEntry>& entries() const { return entries_; }
  // The last entry of `step` for `station`, if any.
  const JournalEntry* find(Step step, int station) const;
  bool has(Step step, int station) const { return find(step, station) != nullptr; }
  const std::filesystem::path& file() const { return file_; }

 private:
  Journal(std::filesystem::path file, int fd, std::vector<JournalEntry> entries)
      : file_(std::move(file)), fd_(fd), entries_(std::move(entries)) {}
  std::filesystem::path file_;
  int fd_ = -1;
  std::vector<JournalEntry> entries_;
};

// Holds SESSION/.lock (flock) for the life of the object, so that a second process writing
// into the same session is refused. The kernel releases the lock when the holder dies, even
// by kill -9, so a stale lock never blocks a resume.
class SessionLock {
 public:
  static Result<SessionLock> acquire(const std::filesystem::path& session_dir);
  SessionLock(SessionLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  SessionLock& operator=(SessionLock&&) = delete;
  ~SessionLock();

 private:
  explicit SessionLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace tlsbim::acq
