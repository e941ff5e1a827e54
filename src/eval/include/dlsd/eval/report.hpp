// Output of `deeplsd eval`: Markdown tables shaped like the paper's Table 1 (one column per
// detector), JSON for machines, and PNG plots drawn with OpenCV.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "dlsd/eval/runner.hpp"

namespace dlsd::eval {

// Rows: Struct-Rep@1/@3, Struct-LE@50, Orth-Rep@1/@3, Orth-LE@50, H estim., lines/image, time.
std::string markdown_table(const ProtocolRun& run);
// Rows: VP error, AUC, consistency at 1/3/5/10 px, VPs/image.
std::string markdown_vp_table(const std::vector<VpRun>& runs);

nlohmann::json to_json(const ProtocolRun& run, bool per_pair = true);
nlohmann::json to_json(const std::vector<VpRun>& runs);

// Repeatability vs threshold (1..5 px), struct and orth panels, one curve per detector.
void plot_repeatability(const ProtocolRun& run, const std::string& png_path);
// VP consistency vs tolerance (1..10 px), one curve per detector.
void plot_vp_consistency(const std::vector<VpRun>& runs, const std::string& png_path);

}  // namespace dlsd::eval
