// tlsbim import: scan files (PCD, PLY, PTX, XYZ, E57) into a session directory that
// `tlsbim register` and `tlsbim model` take as they take a device session
// (docs/session-format.md, "An imported session"). One station per scan, in the order of
// the files and of the scans within them; the scan stays in its scanner frame and the
// file's pose, when it has one, becomes the station's prior.
//
// Durability: the session is built under a temporary name beside SESSION and renamed to it
// only when every scan is in, so SESSION appears complete or not at all.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/common/progress.hpp"

namespace tlsbim::acq {

enum class ImportPrior {
  file,      // the file's pose where it has one, else the identity
  identity,  // every prior the identity (registration then searches globally)
};

struct ImportOptions {
  double scale_to_m = 1.0;  // --units: m 1, mm 0.001, ft 0.3048
  ImportPrior prior = ImportPrior::file;
  // A room-scale scan whose median range lies outside [min, max] m is in other units than
  // the ones given (a cloud in millimetres spans thousands of units).
  double min_median_range_m = 0.05, max_median_range_m = 200.0;
};

struct ImportedStation {
  int index = 0;
  std::string source;  // "file.e57 scan 2 'Station 3'"
  std::uint64_t records = 0, invalid = 0, non_finite = 0, points = 0;
  double median_range_m = 0.0;
  bool file_pose = false;  // the prior came from the file
};

struct ImportReport {
  std::filesystem::path session;
  std::vector<ImportedStation> stations;
};

// Parses "m", "mm", "cm", "ft", "in" into metres per unit.
Result<double> parse_units(const std::string& units);

Result<ImportReport> import_scans(const std::vector<std::filesystem::path>& files, const std::filesystem::path& session_dir,
                                  const ImportOptions& options, const ProgressOptions& progress = {});

}  // namespace tlsbim::acq
