#pragma once

// repeat.csv: one row per repeat frame, the same for `retrace repeat` (a
// replayed flight) and `retrace fly` (a live one).

#include <cstddef>
#include <fstream>
#include <string>

#include "retrace/core/status.h"
#include "retrace/navigator/navigator.h"

namespace retrace::cli {

class RepeatCsv {
 public:
  // Creates `path` and writes the header.
  Status Open(const std::string& path);
  // `image`: the frame's file name, or what the camera frame was.
  void Row(std::size_t frame, const std::string& image, const FrameResult& step);
  void Close() { out_.close(); }

 private:
  std::ofstream out_;
};

}  // namespace retrace::cli
