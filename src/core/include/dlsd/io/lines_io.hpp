// Segment files: the formats every command reads and writes (README "Output formats").
//   .json  {"width": W, "height": H, "lines": [[x1, y1, x2, y2], ...], "scores": [...],
//           plus any extra per-line arrays (e.g. "widths", "nfa")}
//   .csv   header "x1,y1,x2,y2[,score]" then one line per segment
//   .txt   LIMAP style: first the count N, then N lines "x1 y1 x2 y2"
//   .npy   float32 array N x 2 x 2 ([[x1, y1], [x2, y2]] per segment)
// Coordinates are in pixels of the input image, x = column, y = row; the convention (pixel
// centre at integer or at +0.5) is the writer's and is documented per command.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "dlsd/segment.hpp"

namespace dlsd::io {

struct LinesFile {
  int width = 0, height = 0;  // image size (0 when unknown, e.g. .txt/.npy input)
  Segments lines;
  std::vector<double> scores;                           // empty or one per line
  std::map<std::string, std::vector<double>> extra;     // json only: per-line arrays
};

// Format by extension (.json .csv .txt .npy); throws dlsd::Error(Usage) for another one.
void write_lines(const std::string& path, const LinesFile& f);
// Throws dlsd::Error(Input) naming the file and the problem (missing, malformed, NaN).
LinesFile read_lines(const std::string& path);
bool is_lines_extension(const std::string& path);

}  // namespace dlsd::io
