#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace::cli {

// Exit codes of the retrace tool.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the work failed (bad input, I/O)
inline constexpr int kExitUsage = 2;    // the command line was wrong (CLI11)

// Prints "retrace: <message>" to stderr and returns kExitFailure.
int Fail(const std::string& message);
int Fail(const Status& status);

// Reads an image for the feature engine, in grey. A missing file, a
// directory, or bytes OpenCV cannot decode each get their own message.
Status ReadImage(const std::string& path, cv::Mat* image);

}  // namespace retrace::cli
