// Resumable training state: OUT.ckpt/{weights.dlsd, adam.bin, state.json}.
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include "dlsd/cpu/trainer.hpp"

namespace dlsd::train {

struct LoopState {
  int64_t step = 0;
  double lr = 1e-3;
  double best_val = 1e30;
  int bad_validations = 0;  // ReduceLROnPlateau counter
  double elapsed_s = 0;     // training wall time over all sessions
  std::string rng;          // std::mt19937_64 state, textual
};

// Writes atomically (a temporary folder renamed over the old one).
void save_checkpoint(const std::string& dir, const cpu::Trainer& t, const LoopState& s);
// Restores weights, Adam state and the loop state; throws Error(Input) on a bad checkpoint.
LoopState load_checkpoint(const std::string& dir, cpu::Trainer& t);

}  // namespace dlsd::train
