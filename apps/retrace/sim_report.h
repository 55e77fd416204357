#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "retrace/core/status.h"
#include "retrace/sim/simulation.h"

namespace retrace::cli {

// Ground truth as CSV: time_s,x,y,z,heading_deg,segment,state.
Status WriteTruth(const std::string& path, const std::vector<sim::Sample>& samples);
// What the navigator made of each repeat frame, beside the truth.
Status WriteSteps(const std::string& path, const sim::RepeatRun& run);
Status ReadTruth(const std::string& path, std::vector<sim::Sample>* samples);

// The figures of one simulated repeat, keys as `retrace sim --json` prints them.
nlohmann::json RepeatMetrics(const sim::RepeatRun& run);

// DIR/index.html with top and side views, errors over time, box plots of
// the errors (Figs. 21-23) and the strip of matched features (Fig. 20).
Status WriteRepeatReport(const std::string& dir, const std::vector<sim::Sample>& taught, const sim::RepeatRun& run);

// OUT/index.html of a batch: completion per scenario (false finishes
// counted apart), box plots of the end and cross-track errors per
// scenario, and the top views of the worst flights. `rows` as `sim batch
// --json` prints them (seed, scenario, completed, end_error_m ...).
Status WriteBatchReport(const std::string& out, const nlohmann::json& rows);

}  // namespace retrace::cli
