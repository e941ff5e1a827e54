// Painting convex polygons with area-coverage anti-aliasing: the renderer of the exactly
// labelled synthetic scenes (training data, the Manhattan VP scenes of src/eval, the long-edge
// test), whose edges are then rasterized into DF/AF by rasterize.hpp.
#pragma once

#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::gt {

// A convex polygon (either orientation) of grey level `value`, in pixel-centre coordinates.
struct ConvexPolygon {
  std::vector<Point2> v;
  double value = 0;
};

// Paints the polygons in order (later ones cover earlier ones) on `img`: each pixel (the unit
// square around its centre) takes value * coverage + old * (1 - coverage), the coverage by
// 16 x 16 supersampling where an edge passes within the pixel, exact elsewhere.
void paint_convex_polygons(Image<float>& img, const std::vector<ConvexPolygon>& polys);

}  // namespace dlsd::gt
