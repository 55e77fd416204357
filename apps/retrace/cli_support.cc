#include "apps/retrace/cli_support.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"
#include "retrace/core/image_header.h"
#include "retrace/core/jpeg.h"

namespace retrace::cli {

std::string CsvQuoted(const std::string& text) {
  std::string quoted = "\"";
  for (const char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::string CsvField(const std::string& text) {
  return text.find_first_of(",\"\r\n") == std::string::npos ? text : CsvQuoted(text);
}

void FrameProblems::Report(const std::string& message) {
  if (count_ == 0) first_ = message;
  if (++count_ <= shown_) std::cerr << (layout_ == Layout::kBesideProgressBar ? "\n" : "") << message << "\n";
}

void FrameProblems::PrintRest() const {
  if (count_ > shown_) {
    std::cerr << fmt::format("... and {} more frame problem(s) like these ({} in all)\n", count_ - shown_, count_);
  }
}

namespace {
std::atomic<bool> g_stop_requested{false};
extern "C" void RequestStop(int) { g_stop_requested = true; }
}  // namespace

StopOnSignal::StopOnSignal() {
  g_stop_requested = false;
  previous_int_ = std::signal(SIGINT, RequestStop);
  previous_term_ = std::signal(SIGTERM, RequestStop);
}

StopOnSignal::~StopOnSignal() {
  std::signal(SIGINT, previous_int_);
  std::signal(SIGTERM, previous_term_);
}

const std::atomic<bool>* StopOnSignal::flag() const { return &g_stop_requested; }
bool StopOnSignal::TakeRequest() { return g_stop_requested.exchange(false); }

int Fail(const std::string& message) {
  std::cerr << "retrace: " << message << "\n";
  return kExitFailure;
}

int Fail(const Status& status) { return Fail(status.message()); }

namespace {

std::int64_t max_image_pixels = kMaxImagePixels;

// A file larger than any image of kMaxImagePixels could be (16-bit RGBA,
// uncompressed, with room for metadata) is not read into memory.
constexpr std::uintmax_t kMaxImageFileBytes = std::uintmax_t{kMaxImagePixels} * 8 + (64u << 20);

Status ReadFileBytes(const std::string& path, std::vector<std::uint8_t>* bytes) {
  namespace fs = std::filesystem;
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  if (status.type() == fs::file_type::not_found) return Status::NotFound("no such file: " + path);
  if (error) return Status::IoError("cannot read " + path + ": " + error.message());
  if (fs::is_directory(status)) return Status::InvalidArgument(path + " is a directory, not an image");
  if (!fs::is_regular_file(status)) return Status::InvalidArgument(path + " is not a regular file");
  const std::uintmax_t size = fs::file_size(path, error);
  if (error) return Status::IoError("cannot read " + path + ": " + error.message());
  if (size > kMaxImageFileBytes) {
    return Status::InvalidArgument(
        fmt::format("{} is {} MB, larger than any image of {} MP can be", path, size >> 20, kMaxImagePixels / 1000000));
  }
  std::ifstream in(path, std::ios::binary);
  bytes->resize(size);
  if (!in || !in.read(reinterpret_cast<char*>(bytes->data()), static_cast<std::streamsize>(size))) {
    return Status::IoError("cannot read " + path);
  }
  return Status::Ok();
}

}  // namespace

std::int64_t MaxImagePixels() { return max_image_pixels; }
void SetMaxImagePixels(std::int64_t pixels) { max_image_pixels = std::clamp<std::int64_t>(pixels, 1, kMaxImagePixels); }

Status ReadImage(const std::string& path, cv::Mat* image) {
  image->release();
  std::vector<std::uint8_t> bytes;
  Status status = ReadFileBytes(path, &bytes);
  if (!status.ok()) return status;
  ImageHeader header;
  status = ReadImageHeader(bytes.data(), bytes.size(), &header);
  if (!status.ok()) return Status(status.code(), path + " is not an image retrace can read: " + status.message());
  status = CheckImagePixels(header.width, header.height, MaxImagePixels(), path);
  if (!status.ok()) return status;
  if (header.format == ImageFormat::kJpeg) {
    return DecodeJpeg(bytes, image, true, MaxImagePixels()).WithContext(path);
  }
  try {
    *image = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    image->release();
    return Status::CorruptData(path + " cannot be decoded: " + e.what());
  }
  if (image->empty()) {
    return Status::CorruptData(path + " is not an image OpenCV can decode (corrupt, truncated, or another format)");
  }
  if (image->cols != header.width || image->rows != header.height) {
    const std::string declared = fmt::format("{}x{}", header.width, header.height);
    image->release();
    return Status::CorruptData(path + " decodes to another size than its header declares (" + declared + ")");
  }
  return Status::Ok();
}

Status ReadImageAtSize(const std::string& path, cv::Size size, cv::Mat* image) {
  Status status = ReadImage(path, image);
  if (!status.ok() || image->size() == size) return status;
  const double aspect = static_cast<double>(image->cols) / image->rows;
  const double wanted = static_cast<double>(size.width) / size.height;
  if (std::abs(aspect / wanted - 1) > 0.02) {
    return Status::InvalidArgument(
        fmt::format("{} is {}x{} but the reference images are {}x{}: the aspect ratios differ, so scaling "
                    "cannot make them comparable",
                    path, image->cols, image->rows, size.width, size.height));
  }
  cv::Mat scaled;
  cv::resize(*image, scaled, size, 0, 0, image->cols > size.width ? cv::INTER_AREA : cv::INTER_LINEAR);
  *image = std::move(scaled);
  return Status::Ok();
}

Status ListImages(const std::string& directory, std::vector<std::string>* paths) {
  namespace fs = std::filesystem;
  paths->clear();
  std::error_code error;
  const fs::file_status status = fs::status(directory, error);
  if (status.type() == fs::file_type::not_found) return Status::NotFound("no such folder: " + directory);
  if (error) return Status::IoError("cannot read " + directory + ": " + error.message());
  if (!fs::is_directory(status)) return Status::InvalidArgument(directory + " is a file, not a folder of images");
  static const char* const kExtensions[] = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"};
  // Iterated with error codes throughout: the range-for's ++ throws.
  for (fs::directory_iterator it(directory, error), end; !error && it != end; it.increment(error)) {
    std::string extension = it->path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (std::find(std::begin(kExtensions), std::end(kExtensions), extension) == std::end(kExtensions)) continue;
    std::error_code entry_error;
    const bool regular = it->is_regular_file(entry_error);
    // An image name that is a symlink loop, a dangling link or a folder is
    // named: skipping it would drop a frame without a word.
    if (entry_error) {
      return Status::IoError("cannot read " + it->path().string() + ": " + entry_error.message());
    }
    if (!regular) return Status::InvalidArgument(it->path().string() + " is not a regular file");
    paths->push_back(it->path().string());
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
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = done_ > 0 ? seconds * (total_ - done_) / done_ : 0;
  constexpr int kWidth = 30;
  const int filled = done_ * kWidth / total_;
  const std::string bar = std::string(filled, '#') + std::string(kWidth - filled, '.');
  const std::string line =
      fmt::format("{} [{}] {}/{} {:.0f}s elapsed, {:.0f}s left", label_, bar, done_, total_, seconds, eta);
  if (terminal_) {
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

}  // namespace retrace::cli
