#include "apps/retrace/plots.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace retrace::cli {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrey(200, 200, 200);

void PutCentred(cv::Mat& image, const std::string& text, cv::Point centre, double scale) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  cv::putText(image, text, {centre.x - size.width / 2, centre.y + size.height / 2}, kFont, scale, kBlack, 1,
              cv::LINE_AA);
}

void PutVertical(cv::Mat& image, const std::string& text, cv::Point centre, double scale) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  cv::Mat strip(size.height + baseline + 4, size.width + 4, CV_8UC3, cv::Scalar::all(255));
  cv::putText(strip, text, {2, size.height + 2}, kFont, scale, kBlack, 1, cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect where(centre.x - rotated.cols / 2, centre.y - rotated.rows / 2, rotated.cols, rotated.rows);
  if ((where & cv::Rect(0, 0, image.cols, image.rows)) == where) rotated.copyTo(image(where));
}

// 1, 2 or 5 times a power of ten, giving about `count` ticks over the span.
double NiceStep(double span, int count) {
  if (!(span > 0)) return 1;
  const double raw = span / count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * power >= raw) return m * power;
  }
  return 10 * power;
}

std::string TickText(double v, double step) {
  if (std::abs(v) < step * 1e-6) v = 0;  // no "-0.0"
  return step >= 1 ? fmt::format("{:.0f}", v) : step >= 0.1 ? fmt::format("{:.1f}", v) : fmt::format("{:.2f}", v);
}

// Widens [*low, *high] by 5 % each way, and a flat range to a unit one.
void PadRange(double* low, double* high) {
  if (*high == *low) *high = *low + 1;
  const double pad = 0.05 * (*high - *low);
  *low -= pad;
  *high += pad;
}

// The y axis: grid lines across `area` and tick labels left of it.
template <class ToY>
void DrawYTicks(cv::Mat& image, const cv::Rect& area, double y0, double y1, ToY to_y) {
  const double step = NiceStep(y1 - y0, 6);
  for (double y = std::ceil(y0 / step) * step; y <= y1 + 1e-9; y += step) {
    cv::line(image, {area.x, to_y(y)}, {area.x + area.width, to_y(y)}, kGrey, 1);
    PutCentred(image, TickText(y, step), {area.x - 30, to_y(y)}, 0.4);
  }
}

}  // namespace

Status WriteImage(const std::string& path, const cv::Mat& image) {
  try {
    if (cv::imwrite(path, image)) return Status::Ok();
  } catch (const cv::Exception& e) {
    return Status::IoError("cannot write " + path + ": " + e.what());
  }
  return Status::IoError("cannot write " + path + " (is the folder writable?)");
}

cv::Scalar SeriesColour(int index) {
  static const cv::Scalar kColours[] = {{180, 119, 31},  {14, 127, 255}, {44, 160, 44},   {40, 39, 214},
                                        {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {127, 127, 127}};
  return kColours[index % 8];
}

Status WriteLinePlot(const std::string& path, const std::vector<Series>& series, const PlotLabels& labels, int width,
                     int height) {
  double x0 = std::numeric_limits<double>::max(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const Series& s : series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (x0 > x1) return Status::InvalidArgument("plot " + path + ": no finite points to draw");
  if (x1 == x0) x1 = x0 + 1;
  PadRange(&y0, &y1);

  cv::Mat image(height, width, CV_8UC3, cv::Scalar::all(255));
  const cv::Rect area(80, 50, width - 80 - 170, height - 50 - 60);
  auto to_pixel = [&](double x, double y) {
    return cv::Point(area.x + static_cast<int>(std::lround((x - x0) / (x1 - x0) * area.width)),
                     area.y + area.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * area.height)));
  };
  const double x_step = NiceStep(x1 - x0, 8);
  for (double x = std::ceil(x0 / x_step) * x_step; x <= x1 + 1e-9; x += x_step) {
    const cv::Point p = to_pixel(x, y0);
    cv::line(image, p, {p.x, area.y}, kGrey, 1);
    PutCentred(image, TickText(x, x_step), {p.x, area.y + area.height + 15}, 0.4);
  }
  DrawYTicks(image, area, y0, y1, [&](double y) { return to_pixel(x0, y).y; });
  cv::rectangle(image, area, kBlack, 1);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    std::vector<cv::Point> points;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) points.push_back(to_pixel(s.x[i], s.y[i]));
    }
    cv::polylines(image, points, false, s.colour, 2, cv::LINE_AA);
    const int legend_y = area.y + 10 + 22 * static_cast<int>(k);
    cv::line(image, {area.x + area.width + 12, legend_y}, {area.x + area.width + 36, legend_y}, s.colour, 3);
    cv::putText(image, s.label, {area.x + area.width + 42, legend_y + 5}, kFont, 0.45, kBlack, 1, cv::LINE_AA);
  }
  PutCentred(image, labels.title, {width / 2, 22}, 0.6);
  PutCentred(image, labels.x_label, {area.x + area.width / 2, height - 18}, 0.5);
  PutVertical(image, labels.y_label, {20, area.y + area.height / 2}, 0.5);
  return WriteImage(path, image);
}

Status WriteHeatMap(const std::string& path, const cv::Mat& values, const std::vector<cv::Point>& marks,
                    const PlotLabels& labels) {
  if (values.empty() || values.type() != CV_64F) {
    return Status::InvalidArgument("heat map " + path + ": needs a non-empty CV_64F matrix");
  }
  cv::Mat scaled(values.rows, values.cols, CV_8U);
  for (int r = 0; r < values.rows; ++r) {
    double low = 0, high = 0;
    cv::minMaxLoc(values.row(r), &low, &high);
    for (int c = 0; c < values.cols; ++c) {
      const double v = values.at<double>(r, c);
      scaled.at<std::uint8_t>(r, c) =
          high > 0 && std::isfinite(v) ? cv::saturate_cast<std::uint8_t>(255 * v / high) : 0;
    }
  }
  cv::Mat colour;
  cv::applyColorMap(scaled, colour, cv::COLORMAP_VIRIDIS);
  const int cell = std::clamp(700 / std::max(values.rows, values.cols), 2, 24);
  cv::Mat big;
  cv::resize(colour, big, {values.cols * cell, values.rows * cell}, 0, 0, cv::INTER_NEAREST);
  for (const cv::Point& m : marks) {
    if (m.x < 0 || m.y < 0 || m.x >= values.cols || m.y >= values.rows) continue;
    cv::rectangle(big, cv::Rect(m.x * cell, m.y * cell, cell, cell), cv::Scalar::all(255), 1);
  }
  const int left = 70, top = 45, bottom = 55, right = 20;
  cv::Mat image(big.rows + top + bottom, big.cols + left + right, CV_8UC3, cv::Scalar::all(255));
  big.copyTo(image(cv::Rect(left, top, big.cols, big.rows)));
  const double col_step = NiceStep(values.cols, 8);
  for (double c = 0; c < values.cols; c += col_step) {
    const int x = left + static_cast<int>(c) * cell + cell / 2;
    cv::line(image, {x, top + big.rows}, {x, top + big.rows + 4}, kBlack, 1);
    PutCentred(image, TickText(c, col_step), {x, top + big.rows + 14}, 0.4);
  }
  const double row_step = NiceStep(values.rows, 8);
  for (double r = 0; r < values.rows; r += row_step) {
    const int y = top + static_cast<int>(r) * cell + cell / 2;
    cv::line(image, {left - 4, y}, {left, y}, kBlack, 1);
    PutCentred(image, TickText(r, row_step), {left - 22, y}, 0.4);
  }
  PutCentred(image, labels.title, {image.cols / 2, 20}, 0.55);
  PutCentred(image, labels.x_label, {left + big.cols / 2, image.rows - 15}, 0.5);
  PutVertical(image, labels.y_label, {14, top + big.rows / 2}, 0.5);
  return WriteImage(path, image);
}

namespace {

double Quantile(const std::vector<double>& sorted, double q) {
  const double at = q * static_cast<double>(sorted.size() - 1);
  const auto low = static_cast<std::size_t>(std::floor(at));
  const std::size_t high = std::min(low + 1, sorted.size() - 1);
  return sorted[low] + (at - static_cast<double>(low)) * (sorted[high] - sorted[low]);
}

}  // namespace

Status WriteBoxPlot(const std::string& path, const std::vector<BoxGroup>& groups, const PlotLabels& labels, int width,
                    int height) {
  std::vector<std::vector<double>> sorted;
  double y0 = std::numeric_limits<double>::max(), y1 = -y0;
  for (const BoxGroup& g : groups) {
    std::vector<double> v;
    for (double x : g.values) {
      if (std::isfinite(x)) v.push_back(x);
    }
    std::sort(v.begin(), v.end());
    if (!v.empty()) {
      y0 = std::min(y0, v.front());
      y1 = std::max(y1, v.back());
    }
    sorted.push_back(std::move(v));
  }
  if (y0 > y1) return Status::InvalidArgument("box plot " + path + ": no finite values to draw");
  y0 = std::min(y0, 0.0);
  PadRange(&y0, &y1);
  cv::Mat image(height, width, CV_8UC3, cv::Scalar::all(255));
  const cv::Rect area(80, 50, width - 80 - 30, height - 50 - 60);
  auto to_y = [&](double y) {
    return area.y + area.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * area.height));
  };
  DrawYTicks(image, area, y0, y1, to_y);
  cv::rectangle(image, area, kBlack, 1);
  const int slot = area.width / std::max<int>(1, static_cast<int>(groups.size()));
  for (std::size_t k = 0; k < groups.size(); ++k) {
    const int centre = area.x + slot * static_cast<int>(k) + slot / 2;
    PutCentred(image, groups[k].label, {centre, area.y + area.height + 15}, 0.45);
    const std::vector<double>& v = sorted[k];
    if (v.empty()) continue;
    const double q1 = Quantile(v, 0.25), median = Quantile(v, 0.5), q3 = Quantile(v, 0.75);
    const double reach = 1.5 * (q3 - q1);
    const double low = *std::lower_bound(v.begin(), v.end(), q1 - reach);
    const double high = *(std::upper_bound(v.begin(), v.end(), q3 + reach) - 1);
    const int half = std::max(6, slot / 5);
    const cv::Scalar colour = SeriesColour(static_cast<int>(k));
    cv::line(image, {centre, to_y(low)}, {centre, to_y(q1)}, kBlack, 1);
    cv::line(image, {centre, to_y(q3)}, {centre, to_y(high)}, kBlack, 1);
    cv::line(image, {centre - half / 2, to_y(low)}, {centre + half / 2, to_y(low)}, kBlack, 1);
    cv::line(image, {centre - half / 2, to_y(high)}, {centre + half / 2, to_y(high)}, kBlack, 1);
    cv::rectangle(image, cv::Point(centre - half, to_y(q3)), cv::Point(centre + half, to_y(q1)), colour, cv::FILLED);
    cv::rectangle(image, cv::Point(centre - half, to_y(q3)), cv::Point(centre + half, to_y(q1)), kBlack, 1);
    cv::line(image, {centre - half, to_y(median)}, {centre + half, to_y(median)}, kBlack, 2);
    for (double x : v) {
      if (x < low || x > high) cv::circle(image, {centre, to_y(x)}, 2, colour, 1, cv::LINE_AA);
    }
  }
  PutCentred(image, labels.title, {width / 2, 22}, 0.6);
  PutCentred(image, labels.x_label, {area.x + area.width / 2, height - 18}, 0.5);
  PutVertical(image, labels.y_label, {20, area.y + area.height / 2}, 0.5);
  return WriteImage(path, image);
}

}  // namespace retrace::cli
