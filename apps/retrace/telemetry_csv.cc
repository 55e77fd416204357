#include "apps/retrace/telemetry_csv.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace retrace::cli {
namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) {
    while (!field.empty() && (field.back() == '\r' || field.back() == ' ')) field.pop_back();
    while (!field.empty() && field.front() == ' ') field.erase(field.begin());
    fields.push_back(field);
  }
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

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

}  // namespace

Status ReadTelemetryCsv(const std::string& path, std::vector<TelemetryRow>* rows) {
  rows->clear();
  std::ifstream in(path);
  if (!in) return Status::NotFound("cannot open telemetry file " + path);
  std::string line;
  if (!std::getline(in, line)) return Status::CorruptData(path + " is empty; expected a header row");
  const std::vector<std::string> header = SplitCsv(line);
  const std::vector<std::string> expected = {"image", "timestamp", "heading_deg", "altitude_m"};
  if (header != expected) {
    return Status::CorruptData(path + ": the header must be 'image,timestamp,heading_deg,altitude_m', got '" +
                               line + "'");
  }
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> fields = SplitCsv(line);
    if (fields.size() != 4) {
      return Status::CorruptData(fmt::format("{} line {}: expected 4 fields, got {}", path, number, fields.size()));
    }
    TelemetryRow row;
    row.image = fields[0];
    row.line = number;
    if (row.image.empty()) return Status::CorruptData(fmt::format("{} line {}: no image name", path, number));
    double* targets[3] = {&row.telemetry.timestamp, &row.telemetry.heading_deg, &row.telemetry.altitude_m};
    for (int i = 0; i < 3; ++i) {
      if (!ParseNumber(fields[i + 1], targets[i])) {
        return Status::CorruptData(fmt::format("{} line {}: '{}' is not a number ({})", path, number,
                                               fields[i + 1], expected[i + 1]));
      }
    }
    rows->push_back(row);
  }
  if (rows->empty()) return Status::CorruptData(path + " has a header but no rows");
  return Status::Ok();
}

}  // namespace retrace::cli
