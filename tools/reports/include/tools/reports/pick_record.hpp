#pragma once
/// \file Pick records: what the machine did to one cell (PickConditions, the needle path
/// included), the seedling in it and what the plug model decided, as one JSON object.
/// `cycletest --picks F.jsonl` writes a line per pick; `dem --replay F.jsonl --pick K` runs
/// pick K again in the DEM (with VTK frames if wanted).
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "plant/dem/dem_plug_model.hpp"
#include "plant/pick_observer.hpp"
#include "plant/plug_model.hpp"

namespace rowfeed::tools {

using plant::PickRecord;

/// The record as JSON: {"conditions": {…, "path": [[t_s, tip_depth_mm, tip_gap_mm,
/// needle_angle_deg, lift_mm], …]}, "seedling": {…}, "outcome": {…}}.
nlohmann::json to_json(const PickRecord& r);
/// Parses what to_json wrote; throws ConfigError naming `where` and the bad key.
PickRecord pick_record_from_json(const nlohmann::json& j, const std::string& where);
/// Line `line` (1-based) of a JSONL file of records; throws ConfigError.
PickRecord load_pick_record(const std::string& path, int line);

/// Every record of a JSONL file (blank lines skipped), with the "plug" model that wrote each
/// ("" if the line does not say); throws ConfigError naming the file and line.
std::vector<std::pair<PickRecord, std::string>> load_pick_records(const std::string& path);

/// How a surrogate table reads the cells that another model (the DEM) decided: the table is
/// read at each record's conditions and seedling (SurrogateTable::read, as the model does).
struct SurrogateCheck {
  int picks = 0;                                     ///< records with a seedling
  double recorded_mass_lost = 0.0, table_mass_lost = 0.0;  ///< means, fraction
  double rms_mass_lost = 0.0;                        ///< rms of table - recorded
  double recorded_pull_out_n = 0.0, table_pull_out_n = 0.0;  ///< means, N
  double rms_pull_out_n = 0.0;
  double pull_out_correlation = 0.0;                 ///< Pearson, 0 when either is constant
  int recorded_lifted = 0, recorded_broken = 0;
  double table_lifted = 0.0, table_broken = 0.0;     ///< expected counts: sums of p_lifted, p_broken
};
SurrogateCheck check_surrogate(const plant::dem::SurrogateTable& table,
                               const std::vector<PickRecord>& records);

using plant::PickObserver;

}  // namespace rowfeed::tools
