#include "retrace/heading/heading_cue.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>

#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"
#include "src/heading/cue_internal.h"

namespace retrace {
namespace {

std::string Size(int width, int height) { return std::to_string(width) + "x" + std::to_string(height); }

// Shortest decimal form ("0.25", not "0.250000").
std::string Number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// Pearson correlation of b's profile with a's moved by `shift` columns, over
// their overlap; 0 when that is under half the width or either is flat (no
// sky, or sky everywhere: no evidence either way).
double ProfileCorrelation(const std::vector<double>& a, const std::vector<double>& b, int shift) {
  const int width = static_cast<int>(a.size());
  double sa = 0, sb = 0, sab = 0, saa = 0, sbb = 0;
  int n = 0;
  for (int x = std::max(0, shift); x < std::min(width, width + shift); ++x) {
    const double u = a[static_cast<std::size_t>(x - shift)], v = b[static_cast<std::size_t>(x)];
    sa += u;
    sb += v;
    sab += u * v;
    saa += u * u;
    sbb += v * v;
    ++n;
  }
  if (2 * n < width) return 0;
  const double covariance = sab - sa * sb / n, va = saa - sa * sa / n, vb = sbb - sb * sb / n;
  return va > 1e-9 && vb > 1e-9 ? covariance / std::sqrt(va * vb) : 0;
}

}  // namespace

namespace internal {

Status MakeCueOfAnyImage(const cv::Mat& image, const ImageShiftOptions& options, ImageCue* cue,
                         ImageCueScratch* scratch) {
  *cue = ImageCue{};
  if (Status status = options.Check(); !status.ok()) return status;
  if (Status status = CheckImage8U(image, 1, 1); !status.ok()) return status.WithContext("image shift");
  const cv::Mat& gray = AsGray8(image, &scratch->gray);
  cv::Mat& small = scratch->small;
  cv::resize(gray, small, {}, options.scale, options.scale, cv::INTER_AREA);
  if (static_cast<int>(small.cols * options.template_width) < 4 ||
      static_cast<int>(small.rows * options.template_height) < 4) {
    return Status::InvalidArgument("image shift: " + Size(image.cols, image.rows) +
                                   " is too small for a template at scale " + Number(options.scale));
  }
  cv::resize(gray, scratch->half, {}, options.orientation_scale, options.orientation_scale, cv::INTER_AREA);
  cue->image_width = image.cols;
  cue->image_height = image.rows;
  cue->small_width = small.cols;
  cue->small_height = small.rows;
  cue->grid = ComputeOrientationGrid(scratch->half, options, &scratch->orientation);
  cue->sky = SkyColumnProfile(small, options);
  return Status::Ok();
}

ShiftCurve TemplateShifts(int small_width, int small_height, const ImageShiftOptions& options) {
  ShiftCurve curve;
  const int width = static_cast<int>(small_width * options.template_width);
  if (width < 1 || small_height < 1) return curve;
  const int centre_x = (small_width - width) / 2;
  // Column c places the template's left edge at x = c in a: the scene
  // moved by centre_x - c (scaled) from a to b. Ascending dx = descending c.
  for (int c = small_width - width; c >= 0; --c) {
    curve.dx.push_back((centre_x - c) / options.scale);
    curve.score.push_back(0);
  }
  return curve;
}

Status AddCueTerms(const ImageCue& a, const ImageCue& b, const ImageShiftOptions& options, ShiftCurve* out) {
  if (a.image_width != b.image_width || a.image_height != b.image_height || a.small_width != b.small_width ||
      a.sky.size() != b.sky.size() || a.grid.rows() != b.grid.rows() || a.grid.cols() != b.grid.cols() ||
      a.grid.bins.size() != b.grid.bins.size()) {
    return Status::InvalidArgument("heading cue: the cues come from images of different sizes (" +
                                   Size(a.image_width, a.image_height) + " vs " + Size(b.image_width, b.image_height) +
                                   ")");
  }
  if (options.orientation_weight > 0) {
    const ShiftCurve orientation = OrientationShiftCurve(a.grid, b.grid, options);
    if (orientation.empty()) {
      return Status::InvalidArgument(
          "image shift: " + Size(a.image_width, a.image_height) + " is too small for orientation cells of " +
          std::to_string(options.orientation_cell) + " px at scale " + Number(options.orientation_scale));
    }
    for (std::size_t k = 0; k < out->dx.size(); ++k)
      out->score[k] += options.orientation_weight * orientation.At(out->dx[k]);
  }
  if (options.sky_weight > 0) {
    for (std::size_t k = 0; k < out->dx.size(); ++k) {
      const int shift = static_cast<int>(std::lround(out->dx[k] * options.scale));
      out->score[k] += options.sky_weight * std::max(0.0, ProfileCorrelation(a.sky, b.sky, shift));
    }
  }
  return Status::Ok();
}

}  // namespace internal

Status MakeImageCue(const cv::Mat& image, const ImageShiftOptions& options, ImageCue* cue) {
  ImageCueScratch scratch;
  return MakeImageCue(image, options, cue, &scratch);
}

Status MakeImageCue(const cv::Mat& image, const ImageShiftOptions& options, ImageCue* cue, ImageCueScratch* scratch) {
  if (options.ncc_weight > 0) {
    *cue = ImageCue{};
    return Status::InvalidArgument(
        "heading cue: a cue carries the orientation and sky terms only; its intensity "
        "NCC term (ncc_weight > 0) needs both images (ComputeShiftCurve)");
  }
  return internal::MakeCueOfAnyImage(image, options, cue, scratch);
}

Status CompareImageCues(const ImageCue& a, const ImageCue& b, const ImageShiftOptions& options, ShiftCurve* out) {
  out->dx.clear();
  out->score.clear();
  if (Status status = options.Check(); !status.ok()) return status;
  if (a.image_width == 0 || b.image_width == 0) return Status::InvalidArgument("heading cue: an empty cue");
  *out = internal::TemplateShifts(b.small_width, b.small_height, options);
  Status status = internal::AddCueTerms(a, b, options, out);
  if (!status.ok()) *out = ShiftCurve{};
  return status;
}

// ------------------------------------------------------------ stored form

namespace {

constexpr std::array<std::uint8_t, 4> kMagic = {'R', 'H', 'C', '1'};
// Cell values lie in [0, 1.5] (ComputeOrientationGrid): 170 steps per unit.
constexpr float kCellSteps = 170.0f;
// Far beyond any camera: a header claiming more is damage, not a camera.
constexpr std::uint32_t kMaxSide = 1 << 16;

// The options a cue's content depends on, in a fixed order.
std::array<double, 8> Layout(const ImageShiftOptions& o) {
  return {o.scale,
          o.orientation_scale,
          static_cast<double>(o.orientation_cell),
          static_cast<double>(o.orientation_stride),
          static_cast<double>(o.orientation_bins),
          o.sky_min_brightness,
          o.sky_max_deviation,
          o.sky_top_fraction};
}

}  // namespace

bool SameCueLayout(const ImageShiftOptions& a, const ImageShiftOptions& b) { return Layout(a) == Layout(b); }

namespace {

template <typename T>
void Put(std::vector<std::uint8_t>* bytes, T value) {
  std::uint8_t raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  bytes->insert(bytes->end(), raw, raw + sizeof(T));
}

// Reads little-endian values (the hosts retrace builds on) without ever
// passing the end.
class Cursor {
 public:
  explicit Cursor(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  template <typename T>
  bool Get(T* value) {
    if (bytes_.size() - offset_ < sizeof(T)) return false;
    std::memcpy(value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return true;
  }
  std::span<const std::uint8_t> Take(std::size_t count) {
    if (bytes_.size() - offset_ < count) return {};
    const auto part = bytes_.subspan(offset_, count);
    offset_ += count;
    return part;
  }
  std::size_t left() const { return bytes_.size() - offset_; }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t offset_ = 0;
};

}  // namespace

Status EncodeImageCue(const ImageCue& cue, const ImageShiftOptions& options, std::vector<std::uint8_t>* bytes) {
  bytes->clear();
  if (cue.image_width == 0) return Status::InvalidArgument("heading cue: nothing to encode (an empty cue)");
  if (static_cast<int>(cue.grid.bins.size()) != (cue.grid.bins.empty() ? 0 : options.orientation_bins) ||
      cue.sky.size() != static_cast<std::size_t>(cue.small_width)) {
    return Status::InvalidArgument("heading cue: the cue was not made with these options");
  }
  bytes->insert(bytes->end(), kMagic.begin(), kMagic.end());
  for (int v : {cue.image_width, cue.image_height, cue.small_width, cue.small_height, cue.grid.rows(), cue.grid.cols(),
                static_cast<int>(cue.grid.bins.size())}) {
    Put(bytes, static_cast<std::uint32_t>(v));
  }
  for (double v : Layout(options)) Put(bytes, v);
  for (const cv::Mat& cells : cue.grid.bins) {
    for (int r = 0; r < cells.rows; ++r) {
      const float* row = cells.ptr<float>(r);
      for (int c = 0; c < cells.cols; ++c) {
        bytes->push_back(static_cast<std::uint8_t>(std::clamp(std::lround(row[c] * kCellSteps), 0L, 255L)));
      }
    }
  }
  for (double count : cue.sky) Put(bytes, static_cast<std::uint16_t>(std::clamp(count, 0.0, 65535.0)));
  return Status::Ok();
}

Status DecodeImageCue(std::span<const std::uint8_t> bytes, const ImageShiftOptions& options, ImageCue* cue) {
  *cue = ImageCue{};
  Cursor in(bytes);
  const auto magic = in.Take(kMagic.size());
  if (magic.size() != kMagic.size() || !std::equal(magic.begin(), magic.end(), kMagic.begin())) {
    return Status::CorruptData("heading cue: not a retrace heading cue (bad magic)");
  }
  std::array<std::uint32_t, 7> sizes{};
  for (std::uint32_t& v : sizes) {
    if (!in.Get(&v)) return Status::CorruptData("heading cue: truncated header");
  }
  std::array<double, 8> layout{};
  for (double& v : layout) {
    if (!in.Get(&v)) return Status::CorruptData("heading cue: truncated header");
  }
  if (layout != Layout(options)) {
    return Status::FailedPrecondition(
        "heading cue: made with other cue options (scale, orientation cells or sky "
        "thresholds) than these; it cannot be compared");
  }
  const auto [width, height, small_width, small_height, rows, cols, bins] = sizes;
  const bool no_cells = rows == 0 || cols == 0;
  if (width == 0 || height == 0 || width > kMaxSide || height > kMaxSide || (bins == 0) != no_cells ||
      (bins != 0 && bins != static_cast<std::uint32_t>(options.orientation_bins))) {
    return Status::CorruptData("heading cue: impossible sizes in the header");
  }
  // Everything but the image size follows from it: a header that says
  // otherwise is damaged.
  const auto scaled = [](std::uint32_t side, double scale) {
    return static_cast<std::uint32_t>(cvRound(side * scale));
  };
  const auto cells_along = [&options, &scaled](std::uint32_t side) -> std::uint32_t {
    const std::uint32_t half = scaled(side, options.orientation_scale);
    const auto cell = static_cast<std::uint32_t>(options.orientation_cell);
    return half < cell ? 0 : (half - cell) / static_cast<std::uint32_t>(options.orientation_stride) + 1;
  };
  if (small_width != scaled(width, options.scale) || small_height != scaled(height, options.scale) ||
      rows != cells_along(height) || cols != cells_along(width)) {
    return Status::CorruptData("heading cue: the header's sizes do not follow from its " +
                               Size(static_cast<int>(width), static_cast<int>(height)) + " image");
  }
  const std::size_t cells = static_cast<std::size_t>(rows) * cols;
  if (in.left() != cells * bins + 2 * static_cast<std::size_t>(small_width)) {
    return Status::CorruptData("heading cue: " + std::to_string(in.left()) +
                               " bytes of data where the header asks for " +
                               std::to_string(cells * bins + 2 * static_cast<std::size_t>(small_width)));
  }
  cue->image_width = static_cast<int>(width);
  cue->image_height = static_cast<int>(height);
  cue->small_width = static_cast<int>(small_width);
  cue->small_height = static_cast<int>(small_height);
  for (std::uint32_t k = 0; k < bins; ++k) {
    const auto values = in.Take(cells);
    cv::Mat plane(static_cast<int>(rows), static_cast<int>(cols), CV_32F);
    float* out = plane.ptr<float>(0);
    for (std::size_t i = 0; i < cells; ++i) out[i] = static_cast<float>(values[i]) / kCellSteps;
    cue->grid.bins.push_back(plane);
  }
  cue->sky.resize(small_width);
  for (double& count : cue->sky) {
    std::uint16_t v = 0;
    in.Get(&v);
    count = v;
  }
  return Status::Ok();
}

}  // namespace retrace
