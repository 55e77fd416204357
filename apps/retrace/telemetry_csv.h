#pragma once

#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/route/teach_recorder.h"

namespace retrace::cli {

// One row of a flight log: `image,timestamp,heading_deg,altitude_m`, where
// `image` is a file name in the images folder (or a frame index of a
// video). Empty or "nan" fields stay NaN: the frame is then skipped with a
// warning by the commands, never guessed.
struct TelemetryRow {
  std::string image;
  Telemetry telemetry;
  int line = 0;
};

// Reads the whole CSV. A missing file, a wrong header, or a row with the
// wrong number of fields or a field that is not a number is an error naming
// the line.
Status ReadTelemetryCsv(const std::string& path, std::vector<TelemetryRow>* rows);

}  // namespace retrace::cli
