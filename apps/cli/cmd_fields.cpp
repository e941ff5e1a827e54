// deeplsd fields IMAGE: the raw network output (DF in pixels, AF in radians in [0, pi)) as
// single-channel PFM files, and a picture of both.
#include <filesystem>
#include <iostream>

#include "memory_option.hpp"
#include "command.hpp"
#include "vulkan_options.hpp"
#include "dlsd/detector/detector.hpp"
#include "dlsd/detector/viz.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/io/pfm.hpp"
#include "output.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {
namespace {

struct FieldsArgs {
  std::string image, df, af, viz;
  bool overwrite = false, timings = false, quiet = false;
  DetectorOptions opt;
  ImageArgs image_args;
};

Register reg{"fields", "Network DF/AF of an image as PFM files and a picture", [](CLI::App& app) -> Runner {
  auto a = std::make_shared<FieldsArgs>();
  a->opt.max_side = 4096;
  app.add_option("image", a->image, "input image")->required();
  app.add_option("--weights", a->opt.weights, "model weights (.dlsd); default: the bundled model");
  app.add_option("--device", a->opt.device, "auto | cpu | reference | vulkan | vulkan:<index|name>")->capture_default_str();
  add_precision_option(app, a->opt.precision);
  a->opt.tuning_cache = tuning_cache_dir();
  app.add_option("--df", a->df, "write the distance field (PFM, pixels)");
  app.add_option("--af", a->af, "write the angle field (PFM, radians in [0, pi))");
  app.add_option("--viz", a->viz, "write a picture: DF heat map | AF hue");
  app.add_option("--max-side", a->opt.max_side, "downscale when the longer side exceeds this (0 = native)")->capture_default_str();
  app.add_flag("--multiscale", a->opt.multiscale, "fuse scales 1 and 1.5");
  add_memory_limit(app, a->opt.memory_limit);
  app.add_flag("--timings", a->timings, "print the network time");
  app.add_flag("--overwrite", a->overwrite, "replace existing files");
  app.add_flag("-q,--quiet", a->quiet, "no device or size line on stderr");
  add_image_options(app, a->image_args);
  return [a]() {
    if (a->df.empty() && a->af.empty() && a->viz.empty()) fail(ErrorKind::Usage, "nothing to write: give --df, --af or --viz");
    for (const auto* p : {&a->df, &a->af, &a->viz})
      if (!p->empty() && !a->overwrite && fs::exists(*p))
        fail(ErrorKind::Usage, "'" + *p + "' exists; pass --overwrite to replace it");
    const auto img = io::load_gray(a->image, a->image_args.load());
    a->opt.verbose = !a->quiet;
    Detector det(a->opt);
    const DetectResult r = det.fields(img.view());
    if (!a->df.empty()) io::write_pfm(a->df, r.fields.df.view());
    if (!a->af.empty()) io::write_pfm(a->af, r.fields.af.view());
    if (!a->viz.empty()) viz::save_fields(a->viz, r.fields.df.view(), r.fields.af.view(), float(det.options().lines.r));
    if (a->timings)
      for (const auto& t : r.timings) std::cerr << t.stage << ": " << t.ms << " ms\n";
    if (!a->quiet)
      std::cerr << "deeplsd: fields " << r.fields.df.width() << "x" << r.fields.df.height() << " ("
                << det.backend_name() << (r.tiles > 1 ? ", " + std::to_string(r.tiles) + " tiles" : std::string())
                << ")\n";
    return 0;
  };
}};

}  // namespace
}  // namespace dlsd::cli
