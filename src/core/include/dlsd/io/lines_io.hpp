// Segment files: the formats every command reads and writes (README "Output formats").
//   .json  {"width": W, "height": H, "lines": [[x1, y1, x2, y2], ...], "scores": [...],
//           plus any extra per-line arrays (e.g. "widths", "vp")}
//   .csv   header "x1,y1,x2,y2[,score]" then one line per segment
//   .txt   LIMAP style: first the count N, then N lines "x1 y1 x2 y2[ score]"
//   .npy   float32 array N x 5 (x1, y1, x2, y2, score per row, as LIMAP's detectors return)
//          when there are scores, else (or with WriteOptions::plain_npy) N x 2 x 2
//          ([[x1, y1], [x2, y2]] per segment); read: (N, 2, 2), (N, 4) or (N, 5)
// Every writer writes the scores when there are some (one key, "scores", in JSON).
// Coordinates are in pixels of the input image, x = column, y = row; the convention (pixel
// centre at integer or at +0.5) is the writer's and is documented per command.
#pragma once

#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include "dlsd/segment.hpp"

namespace dlsd::io {

struct LinesFile {
  int width = 0, height = 0;  // image size (0 when unknown, e.g. .txt/.npy input)
  Segments lines;
  std::vector<double> scores;                        // empty or one per line
  std::map<std::string, std::vector<double>> extra;  // json only: per-line arrays
};

struct WriteOptions {
  bool plain_npy = false;  // .npy: N x 2 x 2 without the scores
};
// Format by extension (.json .csv .txt .npy); throws dlsd::Error(Usage) for another one.
void write_lines(const std::string& path, const LinesFile& f, const WriteOptions& opt = {});
// To a stream (e.g. standard output) in `format`: "json" | "csv" | "txt" | "npy".
void write_lines(std::ostream& os, const LinesFile& f, const std::string& format,
                 const WriteOptions& opt = {});
// "json", "csv", "txt" or "npy" for a path with that extension (any case), else "".
std::string lines_format(const std::string& path);
// Throws dlsd::Error(Input) naming the file and the problem (missing, malformed, NaN).
LinesFile read_lines(const std::string& path);
bool is_lines_extension(const std::string& path);
// A segment file that records its image size (.json: width and height > 0) must have been made
// on an image of width x height (`what`: "the image", "the fields"); throws Error(Input) naming
// `path` and both sizes. Files without a size (.csv .txt .npy) pass.
void check_image_size(const LinesFile& f, const std::string& path, int width, int height,
                      const std::string& what);

}  // namespace dlsd::io
