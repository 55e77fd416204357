#include "apps/retrace/telemetry_csv.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace retrace::cli {
namespace {

// A log of a day's flying at 100 Hz is ~350 MB; more is not a log.
constexpr std::uintmax_t kMaxTelemetryBytes = 512u << 20;

// Splits RFC 4180 records, one at a time, keeping the physical line each
// starts on. Unquoted fields are trimmed of spaces; quoted ones kept whole.
class CsvRecords {
 public:
  explicit CsvRecords(std::string_view text) : text_(text) {}
  // False at the end; *error set (and false) on an unterminated quote.
  bool Next(std::vector<std::string>* fields, int* line, std::string* error) {
    fields->clear();
    if (at_ >= text_.size()) return false;
    *line = line_;
    std::string field;
    bool quoted = false, was_quoted = false;
    for (; at_ < text_.size(); ++at_) {
      const char c = text_[at_];
      if (quoted) {
        if (c == '"' && at_ + 1 < text_.size() && text_[at_ + 1] == '"') {
          field += '"';
          ++at_;
        } else if (c == '"') {
          quoted = false;
        } else {
          if (c == '\n') ++line_;
          field += c;
        }
      } else if (c == '"' && Trimmed(field).empty()) {
        quoted = was_quoted = true;
        field.clear();
      } else if (c == ',') {
        fields->push_back(was_quoted ? field : Trimmed(field));
        field.clear();
        was_quoted = false;
      } else if (c == '\n' || c == '\r') {
        if (c == '\r' && at_ + 1 < text_.size() && text_[at_ + 1] == '\n') ++at_;
        ++at_;
        ++line_;
        break;
      } else {
        field += c;
      }
    }
    if (quoted) {
      *error = "a quoted field is never closed";
      return false;
    }
    fields->push_back(was_quoted ? field : Trimmed(field));
    return true;
  }

 private:
  static std::string Trimmed(const std::string& s) {
    const std::size_t first = s.find_first_not_of(" \t");
    return first == std::string::npos ? std::string() : s.substr(first, s.find_last_not_of(" \t") - first + 1);
  }
  std::string_view text_;
  std::size_t at_ = 0;
  int line_ = 1;
};

bool ParseNumber(const std::string& text, double* value) {
  if (text.empty() || text == "nan" || text == "NaN" || text == "NAN") {
    *value = std::nan("");
    return true;
  }
  std::size_t used = 0;
  try {
    *value = std::stod(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size();
}

std::string At(const std::string& name, int line) { return name + " line " + std::to_string(line) + ": "; }

// NaN passes (a frame without telemetry is skipped later, by design); a
// finite value must be within the bounds; infinity never is.
Status CheckBounds(TelemetryRow* row, const TelemetryBounds& bounds, const std::string& name) {
  Telemetry& t = row->telemetry;
  const std::string at = At(name, row->line);
  if (!std::isnan(t.timestamp) && !(std::abs(t.timestamp) <= bounds.max_abs_timestamp_s)) {
    return Status::InvalidArgument(at + "timestamp " + std::to_string(t.timestamp) + " s is not a flight's time");
  }
  if (!std::isnan(t.heading_deg)) {
    if (!(std::abs(t.heading_deg) <= bounds.max_abs_heading_deg)) {
      return Status::InvalidArgument(at + "heading " + std::to_string(t.heading_deg) + " is not an angle in degrees");
    }
    t.heading_deg = std::fmod(t.heading_deg, 360.0);
    if (t.heading_deg < 0) t.heading_deg += 360;
    if (t.heading_deg >= 360) t.heading_deg = 0;  // -1e-17 + 360 rounds to 360
  }
  if (!std::isnan(t.altitude_m) && !(t.altitude_m >= bounds.min_altitude_m && t.altitude_m <= bounds.max_altitude_m)) {
    return Status::InvalidArgument(at + "altitude " + std::to_string(t.altitude_m) + " m is outside [" +
                                   std::to_string(bounds.min_altitude_m) + ", " +
                                   std::to_string(bounds.max_altitude_m) + "]");
  }
  return Status::Ok();
}

Status ParseRow(const std::vector<std::string>& fields, int line, const std::string& name,
                const TelemetryBounds& bounds, TelemetryRow* row) {
  static const char* const kColumns[] = {"timestamp", "heading_deg", "altitude_m"};
  if (fields.size() != 4) {
    return Status::CorruptData(At(name, line) + "expected 4 fields, got " + std::to_string(fields.size()));
  }
  row->image = fields[0];
  row->line = line;
  if (row->image.empty()) return Status::CorruptData(At(name, line) + "no image name");
  double* targets[3] = {&row->telemetry.timestamp, &row->telemetry.heading_deg, &row->telemetry.altitude_m};
  for (int i = 0; i < 3; ++i) {
    if (!ParseNumber(fields[i + 1], targets[i])) {
      const std::string shown = fields[i + 1].size() > 40 ? fields[i + 1].substr(0, 40) + "..." : fields[i + 1];
      return Status::CorruptData(At(name, line) + "'" + shown + "' is not a number (" + kColumns[i] + ")");
    }
  }
  return CheckBounds(row, bounds, name);
}

}  // namespace

Status ParseTelemetryCsv(std::string_view text, const std::string& name, std::vector<TelemetryRow>* rows,
                         const TelemetryBounds& bounds) {
  rows->clear();
  // A NUL is never text: the file is binary (and would be echoed raw).
  if (const std::size_t nul = text.find('\0'); nul != std::string_view::npos) {
    const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(nul), '\n');
    return Status::CorruptData(name + " is not a CSV text file (a NUL byte on line " + std::to_string(line) + ")");
  }
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte-order mark
  CsvRecords records(text);
  std::vector<std::string> fields;
  std::string error;
  int line = 0;
  if (!records.Next(&fields, &line, &error)) {
    return Status::CorruptData(name + (error.empty() ? " is empty; expected a header row" : ": " + error));
  }
  const std::vector<std::string> expected = {"image", "timestamp", "heading_deg", "altitude_m"};
  if (fields != expected) {
    std::string got;
    for (std::size_t i = 0; i < fields.size() && i < 8; ++i) {
      if (i > 0) got += '|';
      got.append(fields[i], 0, 30);
    }
    return Status::CorruptData(name +
                               ": the header must be the 4 columns image,timestamp,heading_deg,altitude_m; "
                               "got " +
                               std::to_string(fields.size()) + " column(s): " + got);
  }
  while (records.Next(&fields, &line, &error)) {
    if (fields.size() == 1 && fields[0].empty()) continue;  // a blank line
    TelemetryRow row;
    Status status = ParseRow(fields, line, name, bounds, &row);
    if (!status.ok()) return status;
    rows->push_back(std::move(row));
  }
  if (!error.empty()) return Status::CorruptData(At(name, line) + error);
  if (rows->empty()) return Status::CorruptData(name + " has a header but no rows");
  return Status::Ok();
}

Status ReadTelemetryCsv(const std::string& path, std::vector<TelemetryRow>* rows) {
  rows->clear();
  std::error_code error;
  const auto status = std::filesystem::status(path, error);
  if (status.type() == std::filesystem::file_type::not_found) {
    return Status::NotFound("cannot open telemetry file " + path);
  }
  if (std::filesystem::is_directory(status)) {
    return Status::InvalidArgument(path + " is a folder; --telemetry takes a CSV file");
  }
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (error) return Status::IoError("cannot read telemetry file " + path + ": " + error.message());
  if (size > kMaxTelemetryBytes) {
    return Status::InvalidArgument(path + " is " + std::to_string(size >> 20) + " MB: not a flight log");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound("cannot open telemetry file " + path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseTelemetryCsv(text, path, rows);
}

}  // namespace retrace::cli
