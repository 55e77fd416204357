// `retrace inspect`: what a route file holds, in words, JSON, or a contact
// sheet of its keyframes.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/route_commands.h"
#include "retrace/core/jpeg.h"
#include "retrace/route/route_store.h"

namespace retrace::cli {
namespace {

struct InspectArgs {
  std::string route;
  std::string contact_sheet;
  bool verify = false;
  bool json = false;
};

// `--verify`: every record read and checked; exits non-zero on any damage.
int RunVerify(const InspectArgs& args, const RouteReader& reader) {
  RouteVerification report;
  const Status status = reader.Verify(&report);
  if (!status.ok()) return Fail(status);
  if (args.json) {
    std::cout << nlohmann::json{{"route", args.route},
                                {"schema_version", report.schema_version},
                                {"checksummed", report.checksummed},
                                {"keyframes", report.keyframes},
                                {"index_stored", report.index_stored},
                                {"heading_cues", report.heading_cues},
                                {"whole", report.whole()},
                                {"problems", report.problems}}
                     .dump()
              << "\n";
    return report.whole() ? kExitOk : kExitFailure;
  }
  constexpr std::size_t kShown = 20;
  for (std::size_t i = 0; i < report.problems.size() && i < kShown; ++i) {
    std::cerr << args.route << ": " << report.problems[i] << "\n";
  }
  if (report.problems.size() > kShown) {
    std::cerr << fmt::format("{}: ... and {} more damaged records\n", args.route, report.problems.size() - kShown);
  }
  if (!report.whole()) {
    std::cerr << fmt::format("{}: DAMAGED: {} problem(s) in {} keyframes; teach the route again\n", args.route,
                             report.problems.size(), report.keyframes);
    return kExitFailure;
  }
  std::cout << fmt::format("{}: whole: {} keyframes, {} heading cues, keyframe index {}; {}\n", args.route,
                           report.keyframes, report.heading_cues, report.index_stored ? "stored" : "not stored",
                           report.checksummed ? "every record matches its checksum"
                                              : fmt::format("route schema {} has no checksums, so only what fails "
                                                            "to decode could be found",
                                                            report.schema_version));
  return kExitOk;
}

// `max_thumbnail_pixels`: the route's camera size; a thumbnail is never
// larger, and one whose header says otherwise is damage, not decoded.
Status WriteContactSheet(const std::string& path, const std::vector<KeyframeRecord>& keyframes,
                         std::int64_t max_thumbnail_pixels) {
  if (!cv::haveImageWriter(path)) {
    return Status::InvalidArgument("cannot write " + path +
                                   ": OpenCV has no writer for that extension (use .png "
                                   "or .jpg)");
  }
  if (keyframes.empty()) {
    return Status::FailedPrecondition(
        "the route has no keyframes (its teach recorded none), so there is no "
        "contact sheet to draw");
  }
  constexpr int kColumns = 8, kCell = 160, kLabel = 18;
  const int rows = (static_cast<int>(keyframes.size()) + kColumns - 1) / kColumns;
  const int cell_height = kCell * 3 / 4 + kLabel;
  cv::Mat sheet(rows * cell_height, kColumns * kCell, CV_8UC3, cv::Scalar::all(40));
  for (std::size_t i = 0; i < keyframes.size(); ++i) {
    const int x = static_cast<int>(i % kColumns) * kCell;
    const int y = static_cast<int>(i / kColumns) * cell_height;
    cv::Mat thumb;
    const bool decoded = !keyframes[i].thumbnail_jpeg.empty() &&
                         DecodeJpeg(keyframes[i].thumbnail_jpeg, &thumb, false, max_thumbnail_pixels).ok();
    if (decoded) {
      cv::Mat fitted;
      cv::resize(thumb, fitted, {kCell - 4, kCell * 3 / 4 - 4});
      fitted.copyTo(sheet(cv::Rect(x + 2, y + 2, fitted.cols, fitted.rows)));
    } else {
      cv::putText(sheet, "no thumbnail", {x + 20, y + kCell / 3}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar::all(160),
                  1, cv::LINE_AA);
    }
    // Keyframe k starts segment k (the last keyframe only ends one).
    const std::string label =
        i + 1 < keyframes.size() ? fmt::format("kf {} | seg {}", i, i) : fmt::format("kf {} | end", i);
    cv::putText(sheet, label, {x + 4, y + cell_height - 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255),
                1, cv::LINE_AA);
  }
  try {
    if (!cv::imwrite(path, sheet)) return Status::IoError("cannot write " + path);
  } catch (const cv::Exception& e) {
    return Status::IoError("cannot write " + path + ": " + e.what());
  }
  return Status::Ok();
}

int RunInspect(const InspectArgs& args) {
  RouteReader reader;
  Status status = reader.Open(args.route);
  if (!status.ok()) return Fail(status);
  if (args.verify) return RunVerify(args, reader);
  std::vector<KeyframeRecord> keyframes(reader.keyframes());
  for (int k = 0; k < reader.keyframes(); ++k) {
    status = reader.Read(k, &keyframes[k]);
    if (!status.ok()) return Fail(status);
  }
  const RouteInfo& info = reader.info();
  std::vector<int> features;
  double altitude_min = 1e300, altitude_max = -1e300;
  for (const KeyframeRecord& k : keyframes) {
    features.push_back(static_cast<int>(k.features.size()));
    altitude_min = std::min(altitude_min, k.altitude_m);
    altitude_max = std::max(altitude_max, k.altitude_m);
  }
  std::vector<int> sorted = features;
  std::sort(sorted.begin(), sorted.end());
  const auto bytes = std::filesystem::file_size(args.route);
  const int n = reader.keyframes();
  const double duration = n > 0 ? keyframes.back().timestamp - keyframes.front().timestamp : 0;
  nlohmann::json options = {
      {"image_width", info.image_width},
      {"image_height", info.image_height},
      {"hessian_threshold", info.extractor.detector.hessian_threshold},
      {"octaves", info.extractor.detector.octaves},
      {"layers_per_octave", info.extractor.detector.layers_per_octave},
      {"upright", info.extractor.detector.upright},
      {"brief_bytes", info.extractor.descriptor.bytes},
      {"brief_kernel", info.extractor.descriptor.kernel_size},
      {"brief_pattern", info.extractor.descriptor.pattern ? "custom" : "default"},
  };
  nlohmann::json out = {
      {"route", args.route},
      {"keyframes", n},
      {"segments", std::max(0, n - 1)},
      {"duration_s", duration},
      {"created", info.created},
      {"file_bytes", bytes},
      {"bytes_per_keyframe", n > 0 ? static_cast<double>(bytes) / n : 0.0},
      {"features_min", n ? sorted.front() : 0},
      {"features_median", n ? sorted[sorted.size() / 2] : 0},
      {"features_max", n ? sorted.back() : 0},
      {"altitude_min_m", n ? altitude_min : 0.0},
      {"altitude_max_m", n ? altitude_max : 0.0},
      {"options", options},
      {"metadata", info.metadata},
      {"schema_version", reader.schema_version()},
      {"checksummed", reader.checksummed()},
  };
  {
    // The stored keyframe index: "stored (N words)", "none" (built and
    // stored at the first repeat), or why it would not be used.
    KeyframeIndexData index;
    const Status stored = reader.ReadIndex(&index);
    out["keyframe_index"] = stored.ok() ? "stored (" + std::to_string(index.vocabulary.size()) + " words)"
                            : stored.code() == StatusCode::kNotFound ? std::string("none")
                                                                     : "unusable: " + stored.message();
  }
  {
    int cues = 0;
    status = reader.CountHeadingCues(&cues);
    if (!status.ok()) return Fail(status);
    out["heading_cues"] = cues;
  }
  nlohmann::json list = nlohmann::json::array();
  for (const KeyframeRecord& k : keyframes) {
    list.push_back({{"index", k.index},
                    {"timestamp", k.timestamp},
                    {"heading_deg", k.heading_deg},
                    {"altitude_m", k.altitude_m},
                    {"features", k.features.size()},
                    {"mean_intensity", k.mean_intensity}});
  }
  out["keyframe_list"] = list;
  if (!args.contact_sheet.empty()) {
    status = WriteContactSheet(args.contact_sheet, keyframes,
                               std::int64_t{reader.info().image_width} * reader.info().image_height);
    if (!status.ok()) return Fail(status);
  }
  if (args.json) {
    std::cout << out.dump() << "\n";
    return kExitOk;
  }
  std::cout << fmt::format(
      "{}\n  {} keyframes ({} segments) over {:.1f} s, taught {} at {}x{}\n"
      "  features per keyframe: min {}, median {}, max {}\n  altitude {:.2f} ... {:.2f} m\n"
      "  {} bytes ({:.1f} KB per keyframe); detector threshold {}, {} octaves, BRIEF kernel {}, {} pattern\n"
      "  route schema {} ({}); keyframe index: {}; heading cues: {} of {} keyframes\n",
      args.route, n, std::max(0, n - 1), duration, info.created, info.image_width, info.image_height,
      out["features_min"].get<int>(), out["features_median"].get<int>(), out["features_max"].get<int>(),
      out["altitude_min_m"].get<double>(), out["altitude_max_m"].get<double>(), bytes,
      out["bytes_per_keyframe"].get<double>() / 1024, info.extractor.detector.hessian_threshold,
      info.extractor.detector.octaves, info.extractor.descriptor.kernel_size,
      info.extractor.descriptor.pattern ? "custom" : "default", reader.schema_version(),
      reader.checksummed() ? "every record checksummed" : "no checksums", out["keyframe_index"].get<std::string>(),
      out["heading_cues"].get<int>(), n);
  std::cout << "  keyframe  time(s)  heading  altitude  features\n";
  for (const KeyframeRecord& k : keyframes) {
    std::cout << fmt::format("  {:8}  {:7.2f}  {:7.1f}  {:8.2f}  {:8}\n", k.index, k.timestamp, k.heading_deg,
                             k.altitude_m, k.features.size());
  }
  if (!args.contact_sheet.empty()) std::cout << "contact sheet written to " << args.contact_sheet << "\n";
  return kExitOk;
}

}  // namespace

void AddInspectCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* cmd = app.add_subcommand("inspect", "Summarise a route file");
  cmd->add_option("route", args->route, "Route file")->required();
  cmd->add_option("--contact-sheet", args->contact_sheet,
                  "Write the keyframe thumbnails with their segments to this PNG");
  cmd->add_flag("--verify", args->verify,
                "Read every record and check it against its checksum; exit 1 if any is damaged");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args, exit_code] { *exit_code = RunInspect(*args); });
}

}  // namespace retrace::cli
