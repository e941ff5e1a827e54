// Rules shared by the commands that read images and write segment files (README "Reliability"):
// how images are read (--pixel-range, --allow-damaged) and where the segments go.
//
// Output rules (-o):
//  - one input named directly (an image file, '-' for standard input, or a stream such as
//    /dev/stdin): -o is a segment file (.json .csv .txt .npy), '-' (standard output, in --format:
//    json by default, csv or txt), or a folder (an existing one, or a name ending in '/'); any
//    other -o is a usage error;
//  - several inputs, a folder, a glob or a list file: -o is a folder (made when absent); a name
//    with a segment or image extension, or '-', is a usage error;
//  - --format names the format of a folder's files or of standard output; with a file -o it
//    must agree with the extension (or be left out);
//  - pictures (--draw, --fields): an image file for one input, a folder in a batch (a name with
//    an image extension is then a usage error).
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "dlsd/io/image_io.hpp"
#include "dlsd/io/lines_io.hpp"

namespace dlsd::cli {

struct ImageArgs {
  std::string range = "auto";
  bool allow_damaged = false;
  io::LoadOptions load() const;  // throws Error(Usage) for a bad --pixel-range
};
// Adds --pixel-range and --allow-damaged.
void add_image_options(CLI::App& app, ImageArgs& a);

struct OutputPlan {
  bool single = true;      // one segment file (or standard output); else a folder of them
  bool to_stdout = false;  // -o -
  std::string format;      // json | csv | txt | npy
  io::WriteOptions write;  // --plain-npy
};
// `single_input`: the inputs are one image named directly. `format_flag`: --format as given
// ("" when absent). `count`: the number of images. `base`: the options already parsed into a
// plan (add_output_options). Throws Error(Usage) on a contradiction.
OutputPlan plan_output(const OutputPlan& base, const std::string& out, const std::string& format_flag,
                       bool single_input, std::size_t count);

// Adds --plain-npy (to plan.write).
void add_output_options(CLI::App& app, OutputPlan& plan);

// Where the pixel-centre coordinates of the library go in an output frame of --frame:
// center and lsd16 (LSD 1.6's origin is the centre of pixel (0, 0)) add 0; corner and pytlsd
// (DeepLSD's Python code: pytlsd on the fields at scale 1, origin at the top-left corner) add
// 0.5. Throws Error(Usage) for another name.
double frame_offset(const std::string& frame);
inline constexpr const char* kFrameHelp =
    "coordinate frame: center (integer = pixel centre, default) | lsd16 (the same: LSD 1.6's) | corner | "
    "pytlsd "
    "(integer = pixel corner, +0.5: DeepLSD's Python output)";
Segment shifted(const Segment& s, double d);

// Checks a picture path (--draw, --fields) against the mode; throws Error(Usage).
void check_picture_path(const std::string& flag, const std::string& path, bool batch);

// Writes `f` to `out` (a file, atomically: a temporary name in the same folder, then a rename)
// or to standard output.
void write_segments(const io::LinesFile& f, const std::string& out, const OutputPlan& plan);

}  // namespace dlsd::cli
