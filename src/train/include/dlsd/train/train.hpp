// The trainer behind `deeplsd train` (issue 10): pseudo-GT data, augmentation, Adam with
// ReduceLROnPlateau, checkpoints every few minutes, resume, CSV log and a PNG of the curves.
//
// Files written next to the output model OUT (e.g. model.dlsd):
//   OUT                 best weights so far by validation loss (fp16 unless --fp32)
//   OUT.ckpt/weights.dlsd, OUT.ckpt/adam.bin, OUT.ckpt/state.json   the resumable checkpoint
//   OUT.log.csv         one row per validation: step, time, lr, train and val losses
//   OUT.curves.png      training and validation loss curves
#pragma once

#include <cstdint>
#include <string>

#include "dlsd/net/model.hpp"
#include "dlsd/train/augment.hpp"

namespace dlsd::train {

struct TrainConfig {
  std::string images, gt;          // training images (recursive) and their `deeplsd gt` folder
  std::string val_images, val_gt;  // validation set (same layout); empty = hold out 5 % of train
  std::string out;                 // output model path (.dlsd)
  std::string init;                // optional initial weights (.dlsd); default random (seeded)
  std::string exclude;             // image list (relative to `images`) kept out: bench/dev/split.txt
  bool resume = false;             // continue from OUT.ckpt
  bool overwrite = false;          // allow replacing an existing OUT when not resuming
  net::NetConfig net = net::NetConfig::tiny();
  int batch = 4;
  double synthetic = 0;  // fraction of examples from synthetic.hpp's exactly labelled scenes
  double lr = 1e-3;
  bool lr_override = false;  // with resume: use lr instead of the checkpoint's (manual decay)
  int64_t max_steps = 200000;
  double max_hours = 0;  // stop after this wall time (0 = no limit); resumable
  int val_every = 250;   // steps between validations (ReduceLROnPlateau steps there)
  int val_max = 64;      // validation images used (centre crops, no augmentation)
  int patience = 10;     // ReduceLROnPlateau patience (validations), factor 0.1
  double min_lr = 1e-6;  // stop when the learning rate falls below this
  double checkpoint_minutes = 5;
  // Every this many steps, the current weights (OUT keeps the best validation loss's) go to
  // snapshot_path(out, step), in OUT's dtype: for selecting a step by detection quality on the
  // development benchmark, which the validation loss does not track. 0 = none.
  int snapshot_every = 0;
  bool fp16 = true;  // dtype of OUT
  uint64_t seed = 0;
  int threads = 0;
  int log_every = 10;  // steps between progress lines
  AugmentOptions aug;
  void validate() const;  // throws Error(Usage)
};

// Runs until max_steps, max_hours, min_lr or SIGINT/SIGTERM (which checkpoints first).
// Returns the number of steps done in total (including resumed ones).
int64_t run_training(const TrainConfig& cfg);

// The progress line's ETA: the seconds until the run stops, at max_steps at the current rate or
// at the wall-time limit (max_hours > 0) if that comes first (`by_hours`).
struct Eta {
  double seconds;
  bool by_hours;
};
Eta training_eta(int64_t steps_left, double steps_per_s, double max_hours, double elapsed_s);

// The snapshot of `step` beside OUT: OUT without its .dlsd extension, then .stepNNNNNN.dlsd
// (six digits at least, so that a folder lists them in step order).
std::string snapshot_path(const std::string& out, int64_t step);

}  // namespace dlsd::train
