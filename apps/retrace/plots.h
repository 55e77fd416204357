#pragma once

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace::cli {

// Small PNG plots drawn with OpenCV, for reports a person reads at a glance.

struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
  cv::Scalar colour;  // BGR
};

struct PlotLabels {
  std::string title;
  std::string x_label;
  std::string y_label;
};

// Lines with axes, ticks and a legend.
Status WriteLinePlot(const std::string& path, const std::vector<Series>& series, const PlotLabels& labels,
                     int width = 900, int height = 500);

// values: rows x cols, CV_64F; each row is scaled to its own maximum and
// drawn with the viridis colour map. `marks` (row, col) pairs, e.g. the
// ground truth, are outlined in white.
Status WriteHeatMap(const std::string& path, const cv::Mat& values, const std::vector<cv::Point>& marks,
                    const PlotLabels& labels);

// One box per group (median, quartiles, whiskers at 1.5 IQR, outliers as
// dots), as the paper's Figs. 21-23 show repeat errors.
struct BoxGroup {
  std::string label;
  std::vector<double> values;
};
Status WriteBoxPlot(const std::string& path, const std::vector<BoxGroup>& groups, const PlotLabels& labels,
                    int width = 600, int height = 450);

// imwrite with a message naming the file when it cannot be written.
Status WriteImage(const std::string& path, const cv::Mat& image);

// A colour per series index that stays readable on white.
cv::Scalar SeriesColour(int index);

}  // namespace retrace::cli
