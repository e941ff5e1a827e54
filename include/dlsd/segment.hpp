// A line segment in image coordinates: x = column, y = row, y down.
// Unless a function says otherwise, integer coordinates are pixel centres.
#pragma once

#include <cmath>
#include <vector>

namespace dlsd {

struct Point2 {
  double x = 0, y = 0;
};

struct Segment {
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;

  double length() const { return std::hypot(x2 - x1, y2 - y1); }
  // Direction angle atan2(dy, dx) in (-pi, pi].
  double angle() const { return std::atan2(y2 - y1, x2 - x1); }
  Point2 mid() const { return {0.5 * (x1 + x2), 0.5 * (y1 + y2)}; }
};

using Segments = std::vector<Segment>;

}  // namespace dlsd
