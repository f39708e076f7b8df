// The session directory (DESIGN.md, "Session directory"): session.json, the manifest, and
// scans/NNN.pcd in the scanner frame. A scan file appears only when complete, and the
// manifest is rewritten atomically after every station, so a crash loses nothing finished.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/inclination.hpp"
#include "tlsbim/common/point_cloud.hpp"
#include "tlsbim/common/pose.hpp"
#include "tlsbim/devices/rfid/tag_reader.hpp"
#include "tlsbim/devices/tls/tls_types.hpp"

namespace tlsbim::acq {

// The scan program, one type from the station config through the driver to session.json
// ("max_range" there is max_range_m).
using ScannerProgram = dev::tls::TlsProgram;

// Station indices read from files are refused above this (a session is a few hundred stations).
inline constexpr int kMaxStationIndex = 99999;

// The tag read, one type from the driver to the session files (the session stamps time_s and
// keeps only reads with an RSSI; the files require it).
using TagRead = dev::rfid::TagRead;

struct StationRecord {
  int index = 0;
  std::string scan_file;   // relative to the session directory, e.g. "scans/003.pcd"
  std::size_t points = 0;
  Pose T_world_scan_odometry = Pose::Identity();  // the prior: odometry pose of the scanner
  std::vector<TagRead> tag_reads;
  std::string status = "done";  // "done" or "failed" (then scan_file may be empty)
  std::string failure;          // why the station, or only its inventory, failed
  int attempts = 1;             // tries of its steps, retries included
  // The TLS unit's dual-axis compensator during the scan (common/inclination.hpp), when it has one.
  std::optional<Inclination> inclination;
  std::string source;  // imported sessions: the file (and the scan within it) this station came from
};

struct SessionManifest {
  std::string format = "tlsbim-session/1";
  std::string scene;
  std::string scene_file;  // the scene's file, when simulated (for evaluation against its truth)
  std::uint64_t seed = 0;
  std::string created_utc;
  std::string acquisition = "direct-simulation";  // or "devices", or "import" (tlsbim import)
  std::optional<ScannerProgram> scanner;         // the scan program, when the station set it
  Pose T_base_scanner = Pose::Identity();
  std::vector<Eigen::Vector3d> plan;  // x, y, yaw_deg (NaN yaw = heading of arrival)
  std::vector<std::pair<std::string, std::string>> devices;  // name, identity and endpoint
  std::vector<StationRecord> stations;  // sorted by index
};

// The scan file name of station `index`: "scans/007.pcd"; its tag reads: "tags/007.json".
std::string scan_file_name(int index);
std::string tag_file_name(int index);

class SessionWriter {
 public:
  // Creates dir and dir/scans. Refuses a directory that already holds a session.
  static Result<SessionWriter> create(const std::filesystem::path& dir, SessionManifest manifest);

  // Opens a session that create() made, to resume it (the manifest as stored).
  static Result<SessionWriter> open(const std::filesystem::path& dir);

  // Writes the station's scan (scanner frame) and then the updated manifest.
  Status add_station(StationRecord record, const PointCloud& cloud_scanner);

  // The steps of a device session, each durable on return: a scan file, a station's tag
  // reads, and the station's record in the manifest (replacing one of the same index).
  Status write_scan(int index, const PointCloud& cloud_scanner) const;
  Status write_tags(int index, const std::vector<TagRead>& reads) const;
  Result<std::vector<TagRead>> read_tags(int index) const;
  Status put_station(StationRecord record);
  Status set_devices(std::vector<std::pair<std::string, std::string>> devices);

  const SessionManifest& manifest() const { return manifest_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  SessionWriter(std::filesystem::path dir, SessionManifest manifest) : dir_(std::move(dir)), manifest_(std::move(manifest)) {}
  Status write_manifest() const;

  std::filesystem::path dir_;
  SessionManifest manifest_;
};

// Reads and checks DIR/session.json: the required keys (format, scene, stations[] with
// index, scan, points, T_world_scan_odometry), unique station indices, every scan it lists
// present and holding the number of points the manifest says.
Result<SessionManifest> read_session(const std::filesystem::path& dir);

// Current UTC time as ISO 8601, e.g. "2026-12-12T07:30:00Z".
std::string utc_now_iso8601();

}  // namespace tlsbim::acq
