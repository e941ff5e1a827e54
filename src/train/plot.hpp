// A PNG of the training curves from the CSV log (OpenCV drawing; no plotting dependency).
#pragma once

#include <string>
#include <vector>

namespace dlsd::train {

struct CurvePoint {
  double step = 0, train = 0, val = 0;
};

// Log-scale loss axis; train in orange, validation in blue. Throws Error(Input) if unwritable.
void plot_curves(const std::string& png, const std::vector<CurvePoint>& pts);

}  // namespace dlsd::train
