#include "apps/retrace/cli_support.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace retrace::cli {

int Fail(const std::string& message) {
  std::cerr << "retrace: " << message << "\n";
  return kExitFailure;
}

int Fail(const Status& status) { return Fail(status.message()); }

Status ReadImage(const std::string& path, cv::Mat* image) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return Status::NotFound("no such file: " + path);
  if (std::filesystem::is_directory(path, error)) return Status::InvalidArgument(path + " is a directory, not an image");
  *image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (image->empty()) {
    return Status::CorruptData(path + " is not an image OpenCV can decode (corrupt, truncated, or another format)");
  }
  return Status::Ok();
}

Status ReadImageAtSize(const std::string& path, cv::Size size, cv::Mat* image) {
  Status status = ReadImage(path, image);
  if (!status.ok() || image->size() == size) return status;
  const double aspect = static_cast<double>(image->cols) / image->rows;
  const double wanted = static_cast<double>(size.width) / size.height;
  if (std::abs(aspect / wanted - 1) > 0.02) {
    return Status::InvalidArgument(fmt::format(
        "{} is {}x{} but the reference images are {}x{}: the aspect ratios differ, so scaling "
        "cannot make them comparable",
        path, image->cols, image->rows, size.width, size.height));
  }
  cv::Mat scaled;
  cv::resize(*image, scaled, size, 0, 0,
             image->cols > size.width ? cv::INTER_AREA : cv::INTER_LINEAR);
  *image = std::move(scaled);
  return Status::Ok();
}

Status ListImages(const std::string& directory, std::vector<std::string>* paths) {
  namespace fs = std::filesystem;
  paths->clear();
  std::error_code error;
  if (!fs::exists(directory, error)) return Status::NotFound("no such folder: " + directory);
  if (!fs::is_directory(directory, error)) {
    return Status::InvalidArgument(directory + " is a file, not a folder of images");
  }
  static const char* const kExtensions[] = {".png", ".jpg", ".jpeg", ".bmp",
                                            ".tif", ".tiff", ".pgm", ".ppm"};
  for (const fs::directory_entry& entry : fs::directory_iterator(directory, error)) {
    if (!entry.is_regular_file()) continue;
    std::string extension = entry.path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (std::find(std::begin(kExtensions), std::end(kExtensions), extension) !=
        std::end(kExtensions)) {
      paths->push_back(entry.path().string());
    }
  }
  if (error) return Status::IoError("cannot list " + directory + ": " + error.message());
  if (paths->empty()) return Status::NotFound(directory + " holds no image files");
  std::sort(paths->begin(), paths->end());
  return Status::Ok();
}

Status LoadFramesResized(const std::string& directory, int step, int offset, int count, cv::Size size,
                         std::vector<cv::Mat>* frames) {
  std::vector<std::string> paths;
  Status status = ListImages(directory, &paths);
  if (!status.ok()) return status;
  for (int i = 0; i < count; ++i) {
    const std::size_t index = static_cast<std::size_t>(offset + i * step) % paths.size();
    cv::Mat image;
    status = ReadImage(paths[index], &image);
    if (!status.ok()) return status;
    cv::Mat scaled;
    cv::resize(image, scaled, size, 0, 0, cv::INTER_AREA);
    frames->push_back(scaled);
  }
  return Status::Ok();
}

ProgressBar::ProgressBar(std::string label, int total)
    : label_(std::move(label)),
      total_(std::max(total, 1)),
      terminal_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()) {
  Draw();
}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Advance(int steps) {
  done_ = std::min(total_, done_ + steps);
  Draw();
}

void ProgressBar::Finish() {
  if (finished_) return;
  finished_ = true;
  if (terminal_) std::fputc('\n', stderr);
}

void ProgressBar::Draw() {
  const int decile = done_ * 10 / total_;
  if (!terminal_ && decile == last_decile_) return;
  last_decile_ = decile;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = done_ > 0 ? seconds * (total_ - done_) / done_ : 0;
  constexpr int kWidth = 30;
  const int filled = done_ * kWidth / total_;
  const std::string bar = std::string(filled, '#') + std::string(kWidth - filled, '.');
  const std::string line = fmt::format("{} [{}] {}/{} {:.0f}s elapsed, {:.0f}s left", label_, bar,
                                       done_, total_, seconds, eta);
  if (terminal_) {
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

}  // namespace retrace::cli
