#include "tlsbim/acquisition/scan_session.hpp"

#include <algorithm>

#include "station_session.hpp"
#include "tlsbim/common/file_io.hpp"
#include "tlsbim/common/log.hpp"

namespace tlsbim::acq {
namespace {

namespace fs = std::filesystem;

// Temporary files of a write that a crash interrupted: never part of the session.
void remove_unfinished_writes(const fs::path& session_dir) {
  for (const char* sub : {"scans", "tags", ""}) {
    std::error_code ec;
    for (const auto& f : fs::directory_iterator(session_dir / sub, ec)) {
      if (f.path().filename().string().find(".tmp.") != std::string::npos) fs::remove(f.path(), ec);
    }
  }
}

Result<SessionWriter> open_store(const StationConfig& config, const fs::path& session_dir, bool resume) {
  if (resume) {
    remove_unfinished_writes(session_dir);
    auto w = SessionWriter::open(session_dir);
    if (!w) return std::move(w).error();
    if (w->manifest().plan.size() != config.plan.size()) {
      return make_error(Errc::invalid_argument, (session_dir / "session.json").string() + ": its plan has " +
                                                    std::to_string(w->manifest().plan.size()) + " stations, the config " +
                                                    config.file.string() + " has " + std::to_string(config.plan.size()) +
                                                    "; resume with the config that started the session");
    }
    return w;
  }
  SessionManifest m;
  m.scene = config.scene.empty() ? std::string("site") : config.scene;
  m.scene_file = config.scene_file;
  m.seed = config.seed;
  m.created_utc = utc_now_iso8601();
  m.acquisition = "devices";
  m.scanner = *config.scanner;
  m.T_base_scanner = *config.T_base_scanner;
  m.plan = config.plan;
  return SessionWriter::create(session_dir, m);
}

// A new session that stopped before its first step (no device there) holds nothing acquired:
// leave no session behind, so that the same command works once the devices do.
void remove_if_empty(const fs::path& session_dir, const Journal& journal) {
  const auto& entries = journal.entries();
  if (!std::all_of(entries.begin(), entries.end(), [](const JournalEntry& e) { return e.step == Step::session_started; })) return;
  std::error_code ec;
  for (const char* f : {"session.json", "journal.jsonl", "robot_pose.json"}) fs::remove(session_dir / f, ec);
  fs::remove(session_dir / "scans", ec);  // only when empty
  fs::remove(session_dir / "tags", ec);
}

}  // namespace

Result<ScanSessionSummary> run_scan_session(const StationConfig& config, const fs::path& session_dir, StationDevices& devices,
                                            const ScanSessionOptions& options) {
  if (auto missing = check_complete(config)) return *missing;
  const bool exists = fs::exists(session_dir / "session.json");
  ScanSessionOptions run_options = options;
  if (options.resume && !exists) {
    // Killed before the manifest existed: nothing was finished, so resuming is starting.
    spdlog::warn("{}: no session stored yet, starting a new one", session_dir.string());
    run_options.resume = false;
  }
  if (!options.resume && exists) {
    return make_error(Errc::invalid_argument, (session_dir / "session.json").string() +
                                                  ": a session is already stored here; pass --resume to continue it or choose another --out");
  }
  if (Status s = ensure_directory(session_dir); !s) return s.error();
  auto lock = SessionLock::acquire(session_dir);
  if (!lock) return std::move(lock).error();
  auto writer = open_store(config, session_dir, run_options.resume);
  if (!writer) return std::move(writer).error();
  auto journal = Journal::open(session_dir / "journal.jsonl");
  if (!journal) return std::move(journal).error();
  SteadyClock steady;
  Clock& clock = options.clock ? *options.clock : steady;
  const auto participant = clock.participate();  // this thread drives, scans and stores
  // The session clock starts at the first run's session_started (count = its Unix time in ms).
  double epoch_s = clock.unix_seconds();
  for (const auto& e : journal->entries()) {
    if (e.step == Step::session_started) {
      epoch_s = static_cast<double>(e.count) / 1000.0 - e.time_s;
      break;
    }
  }
  auto result = StationSession(config, session_dir, run_options, devices, clock, *writer, *journal, epoch_s).run();
  if (!result && !run_options.resume) remove_if_empty(session_dir, *journal);
  return result;
}

void print_summary(std::FILE* out, const ScanSessionSummary& s) {
  std::fprintf(out, "scan session: %zu stations: %zu done, %zu failed", s.stations, s.done, s.failed);
  if (s.already_done) std::fprintf(out, ", %zu finished before the resume", s.already_done);
  std::fprintf(out, "\n  %zu points, %zu tag reads, %zu distinct tags in the session\n", s.points, s.tag_reads, s.distinct_tags);
  std::fprintf(out, "  %.1f s: driving %.1f s, scanning %.1f s, transfer %.1f s, localising %.1f s, other %.1f s\n", s.seconds,
               s.drive_seconds, s.scan_seconds, s.transfer_seconds, s.localise_seconds,
               std::max(0.0, s.seconds - s.drive_seconds - s.scan_seconds - s.transfer_seconds - s.localise_seconds));
  std::fprintf(out, "  retried: %zu\n", s.retries.size());
  for (const auto& r : s.retries) std::fprintf(out, "    %s\n", r.c_str());
  if (!s.pauses.empty()) std::fprintf(out, "  paused: %zu\n", s.pauses.size());
  for (const auto& p : s.pauses) std::fprintf(out, "    %s\n", p.c_str());
  std::fprintf(out, "  failed: %zu\n", s.failures.size());
  for (const auto& f : s.failures) std::fprintf(out, "    %s\n", f.c_str());
}

}  // namespace tlsbim::acq
