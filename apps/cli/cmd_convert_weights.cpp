// deeplsd convert-weights IN OUT [--fp16] [--overwrite]: reads an official DeepLSD checkpoint
// (deeplsd_md.tar / deeplsd_wireframe.tar, a torch.save ZIP archive; no Python needed) or a .dlsd
// file, and writes the project's .dlsd weight file (docs/net.md). Exit 2 on a bad input file.
#include <cstring>
#include <filesystem>
#include <iostream>

#include "command.hpp"
#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/torch_checkpoint.hpp"
#include "dlsd/net/weights_io.hpp"

namespace dlsd::cli {
namespace {

struct Options {
  std::string in, out;
  bool fp16 = false;
  bool overwrite = false;
};

std::string widths_str(const net::NetConfig& c) {
  std::string s;
  for (int w : c.widths) s += (s.empty() ? "" : ",") + std::to_string(w);
  return "[" + s + "]";
}

int run(const Options& o) {
  if (!o.overwrite && std::filesystem::exists(o.out))
    fail(ErrorKind::Usage, "'" + o.out + "' exists; pass --overwrite to replace it");
  const auto bytes = net::read_file_bytes(o.in);
  net::Weights w;
  net::CheckpointInfo info;
  const bool is_dlsd = bytes.size() >= 8 && std::memcmp(bytes.data(), net::kWeightMagic, 8) == 0;
  if (is_dlsd) {
    w = net::parse_weights(bytes, o.in);
  } else {
    w = net::parse_torch_checkpoint(bytes, o.in, &info);
    // The official checkpoints learnt pytlsd's lines (facts 3.3): the detector then shifts
    // their lines by -0.5 px into pixel centres.
    w.frame = net::LineFrame::Pytlsd;
  }
  net::save_weights(o.out, w, o.fp16 ? net::WeightDtype::F16 : net::WeightDtype::F32, o.overwrite);
  const char* kind = w.config == net::NetConfig::full()                 ? "full"
                     : w.config.widths == net::NetConfig::tiny().widths ? "tiny"
                                                                        : "custom";
  std::cout << o.in << ": " << (is_dlsd ? "DeepLSD-VK weight file" : "torch.save checkpoint") << ", "
            << w.tensors.size() << " tensors, " << kind << " widths " << widths_str(w.config)
            << ", r = " << w.config.r << (info.r_from_conf ? " (from conf)" : "") << ", "
            << net::parameter_count(w.config) << " parameters, training frame "
            << (w.frame == net::LineFrame::Pytlsd ? "pytlsd (+0.5 px, corrected at detection)"
                                                  : "pixel centre");
  if (!is_dlsd) {
    std::cout << "; skipped " << info.skipped_num_batches_tracked << " num_batches_tracked"
              << (info.stripped_module_prefix ? ", stripped 'module.' prefix" : "");
    if (!info.top_level_keys.empty()) {
      std::cout << "; top-level keys:";
      for (const auto& k : info.top_level_keys) std::cout << " " << k;
    }
  }
  std::cout << "\nwrote " << o.out << " (" << (o.fp16 ? "fp16" : "fp32") << ")\n";
  return 0;
}

const Register reg{
    "convert-weights", "Convert an official DeepLSD PyTorch checkpoint (.tar) to the .dlsd weight format",
    [](CLI::App& app) -> Runner {
      auto o = std::make_shared<Options>();
      app.add_option("input", o->in, "torch.save checkpoint (e.g. deeplsd_md.tar) or .dlsd file")->required();
      app.add_option("output", o->out, "output .dlsd file")->required();
      app.add_flag("--fp16", o->fp16, "store fp16 (half the size; values rounded to nearest)");
      app.add_flag("--overwrite", o->overwrite, "replace OUTPUT if it exists");
      return [o]() -> int { return run(*o); };
    }};

}  // namespace
}  // namespace dlsd::cli
