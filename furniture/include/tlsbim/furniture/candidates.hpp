// Tags to candidates (issue 13; seed 002, "RFID"): the session's tag reads name the items to
// look for; the FM database gives each its record and model; the rooms it is likely in are
// ranked by the strongest read from a station standing in each (tags are read through walls,
// a wall costs the signal, so the room with the strongest read leads, the others follow).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tlsbim/common/error.hpp"
#include "tlsbim/fmdb/database.hpp"
#include "tlsbim/processing/model.hpp"

namespace tlsbim::furn {

// One read: the tag, its strength and the station (index into the model's stations).
struct TagObservation {
  std::string tag;
  double rssi_dbm = 0.0;
  int station = -1;
};

struct Candidate {
  fmdb::ItemRecord item;
  fmdb::ModelRecord model;
  std::vector<std::string> rooms;  // model room ids, most likely first
  double best_rssi_dbm = -1e9;
  int reads = 0;
};

struct CandidateList {
  std::vector<Candidate> candidates;
  std::vector<std::string> unknown_tags;  // read, but no record holds them
  std::vector<std::string> notes;         // records without a model or a mesh, ...
};

// `model`: the rooms and the stations standing in them (Room::stations).
Result<CandidateList> tags_to_candidates(const std::vector<TagObservation>& reads, const proc::BuildingModel& model,
                                         const fmdb::Database& db);

}  // namespace tlsbim::furn
