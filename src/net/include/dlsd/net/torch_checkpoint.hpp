// Import of official DeepLSD checkpoints (deeplsd_md.tar, deeplsd_wireframe.tar) written by
// torch.save (a ZIP archive holding data.pkl and raw storages; facts section 2), in C++ only:
// a minimal ZIP reader (stored entries) and a minimal unpickler that never executes code.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "dlsd/net/model.hpp"

namespace dlsd::net {

struct CheckpointInfo {
  std::string archive_prefix;  // the folder inside the ZIP, e.g. "deeplsd_md"
  std::vector<std::string>
      top_level_keys;                   // e.g. model, optimizer, conf, epoch (empty for a bare state_dict)
  bool stripped_module_prefix = false;  // keys started with "module." (DataParallel)
  int skipped_num_batches_tracked = 0;  // 20 in an official checkpoint
  bool r_from_conf = false;             // r read from conf.model.line_neighborhood
};

// Parses a whole checkpoint file held in memory: the state_dict under "model" (or "state_dict",
// or the top-level dict itself when it maps names to tensors). Strips a "module." prefix, skips
// num_batches_tracked, converts fp16/fp64 tensors to fp32, detects the widths from the shapes,
// takes r from conf.model.line_neighborhood when present (else 5), and validates everything
// (validate_weights). Any other problem is a dlsd::Error(Input) starting with `source`.
// Never reads outside `bytes` and executes nothing: suitable as a fuzzing entry point.
Weights parse_torch_checkpoint(std::span<const uint8_t> bytes, const std::string& source = "checkpoint",
                               CheckpointInfo* info = nullptr);
Weights load_torch_checkpoint(const std::string& path, CheckpointInfo* info = nullptr);

// Either format, chosen by content: a .dlsd file (magic "DLSDNET\0") or a torch.save checkpoint
// (converted in memory), e.g. for `--weights deeplsd_md.tar`.
Weights load_any_weights(const std::string& path);

}  // namespace dlsd::net
