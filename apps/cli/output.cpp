#include "dlsd/io/codec.hpp"
#include "output.hpp"

#include <filesystem>
#include <iostream>

#include "batch.hpp"
#include "dlsd/error.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {

io::LoadOptions ImageArgs::load() const {
  io::LoadOptions o;
  o.range = io::parse_pixel_range(range);
  if (allow_damaged)
    o.on_damaged = [](const std::string& msg) { std::cerr << "deeplsd: warning: " << msg << "\n"; };
  return o;
}

void add_image_options(CLI::App& app, ImageArgs& a) {
  app.add_option("--pixel-range", a.range,
                 "16-bit and float images to 0-255: auto (16-bit by the bits the data uses, e.g. 12-bit "
                 "0-4095; float by [0,1] or [0,255] when the values fit, else min-max) | full (the type's "
                 "range) | minmax (the image's own min-max, any depth); alpha is composited over white")
      ->capture_default_str();
  app.add_flag("--allow-damaged", a.allow_damaged,
               "decode truncated or corrupt JPEGs with a warning naming the file (default: exit 2)");
}

double frame_offset(const std::string& frame) {
  if (frame == "center" || frame == "lsd16") return 0.0;
  if (frame == "corner" || frame == "pytlsd") return 0.5;
  fail(ErrorKind::Usage, "--frame must be center, corner, pytlsd or lsd16 (got '" + frame + "')");
}

Segment shifted(const Segment& s, double d) {
  return {s.x1 + d, s.y1 + d, s.x2 + d, s.y2 + d};
}

void add_output_options(CLI::App& app, OutputPlan& plan) {
  app.add_flag("--plain-npy", plan.write.plain_npy,
               ".npy as N x 2 x 2 without scores (default: N x 5, x1 y1 x2 y2 score, as LIMAP's detectors)");
}

OutputPlan plan_output(const OutputPlan& base, const std::string& out, const std::string& format_flag,
                       bool single_input, std::size_t count) {
  if (!format_flag.empty() && format_flag != "json" && format_flag != "csv" && format_flag != "txt" &&
      format_flag != "npy")
    fail(ErrorKind::Usage, "--format must be json, csv, txt or npy (got '" + format_flag + "')");
  OutputPlan p = base;
  p.format = format_flag.empty() ? "json" : format_flag;
  if (single_input) {
    if (out == "-") {
      p.to_stdout = true;
      if (p.format == "npy")
        fail(ErrorKind::Usage, "-o - writes json, csv or txt; .npy is binary: give a file");
      return p;
    }
    const std::string ext = io::lines_format(out);
    if (!ext.empty()) {
      if (!format_flag.empty() && format_flag != ext)
        fail(ErrorKind::Usage, "-o " + out + " is a ." + ext + " file but --format is " + format_flag +
                                   ": make them agree or leave --format out");
      p.format = ext;
      return p;
    }
    std::error_code ec;
    if (!fs::is_directory(out, ec) && out.back() != '/')
      fail(ErrorKind::Usage, "-o " + out +
                                 ": not a segment file (.json .csv .txt .npy), '-' (standard output) or a folder "
                                 "(an existing one, or a name ending in '/')");
    p.single = false;
    return p;
  }
  if (out == "-")
    fail(ErrorKind::Usage, "-o -: standard output takes one image, the inputs are " + std::to_string(count) +
                               " images: give an output folder");
  if (io::is_lines_extension(out) || is_image_path(out))
    fail(ErrorKind::Usage, "-o " + out + " names a file, but the inputs are " + std::to_string(count) +
                               " images: give an output folder");
  p.single = false;
  return p;
}

void check_picture_path(const std::string& flag, const std::string& path, bool batch) {
  if (path.empty()) return;
  if (batch && (is_image_path(path) || io::is_lines_extension(path)))
    fail(ErrorKind::Usage,
         flag + " " + path + ": a batch writes one picture per image into a folder; give a folder name");
  if (!batch && !io::codec::can_write(path))
    fail(ErrorKind::Usage, flag + " " + path + ": not an image file name (use .png or .jpg)");
}

void write_segments(const io::LinesFile& f, const std::string& out, const OutputPlan& plan) {
  if (plan.to_stdout) {
    io::write_lines(std::cout, f, plan.format, plan.write);
    std::cout.flush();
    if (!std::cout) fail(ErrorKind::Input, "cannot write the segments to standard output");
    return;
  }
  // A temporary name in the same folder and a rename (atomic within a folder): an interrupted
  // run never leaves a truncated file that a resumed batch would take for a finished image.
  const fs::path o(out);
  const fs::path tmp = o.parent_path() / ("." + o.stem().string() + ".partial" + o.extension().string());
  io::write_lines(tmp.string(), f, plan.write);
  std::error_code ec;
  fs::rename(tmp, o, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    fail(ErrorKind::Input, "cannot write '" + out + "': " + ec.message());
  }
}

}  // namespace dlsd::cli
