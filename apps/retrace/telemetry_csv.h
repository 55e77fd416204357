#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/core/telemetry.h"

namespace retrace::cli {

// One row of a flight log: `image,timestamp,heading_deg,altitude_m`, where
// `image` is a file name in the images folder (or a frame index of a
// video). Empty or "nan" fields stay NaN: the frame is then skipped with a
// warning by the commands, never guessed.
struct TelemetryRow {
  std::string image;
  Telemetry telemetry;
  int line = 0;  // where the row starts in the file (1 = the header)
};

// What a flight log's numbers may be; beyond them a value is a broken log,
// not a flight, and the line is named. Headings are wrapped into [0, 360).
struct TelemetryBounds {
  double max_abs_timestamp_s = 1e10;  // Unix time up to the year 2286, or time since take-off
  double max_abs_heading_deg = 1e6;   // wrapped; beyond this it is not an angle
  double min_altitude_m = -1000;      // below the launch point, e.g. down a valley
  double max_altitude_m = 10000;
};

// Reads the whole CSV (RFC 4180: quoted fields with commas, doubled quotes
// and line breaks; CRLF or LF; a UTF-8 byte-order mark). A missing file, a
// wrong header, a row with the wrong number of fields, a field that is not
// a number or is out of bounds, or binary bytes are errors naming the line.
Status ReadTelemetryCsv(const std::string& path, std::vector<TelemetryRow>* rows);

// The same on text already read; `name` names it in messages.
Status ParseTelemetryCsv(std::string_view text, const std::string& name, std::vector<TelemetryRow>* rows,
                         const TelemetryBounds& bounds = {});

}  // namespace retrace::cli
