// Training data: (image, pseudo-GT) pairs, batches with augmentation, a fixed validation set.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "dlsd/cpu/trainer.hpp"
#include "dlsd/train/augment.hpp"

namespace dlsd::train {

struct Pair {
  std::string image, gt;
};

// Images under `images` (recursive) that have a GT file under `gt` (gt::gt_relative_path).
// Throws Error(Input) when none has one.
std::vector<Pair> list_pairs(const std::string& images, const std::string& gt);

// An image list file: one path a line, '#' comments and blank lines ignored (bench/dev/split.txt).
// Throws Error(Input) naming the file when it cannot be read.
std::vector<std::string> read_image_list(const std::string& path);

// Drops the pairs whose image path relative to `images_root` is in `list` (entries relative to
// the same root) and returns how many were dropped. Throws Error(Input) when the list is not
// empty but none of its entries is a file under images_root: the list belongs to another
// folder. Listed images that exist but have no GT (so are no pair) are not an error.
std::size_t exclude_pairs(std::vector<Pair>& pairs, const std::string& images_root,
                          const std::vector<std::string>& list, const std::string& list_name);

// A batch in the layout cpu::Trainer wants, owning its arrays.
struct Batch {
  int n = 0, h = 0, w = 0;
  std::vector<float> images, df, af, valid;
  cpu::TrainBatch view() const { return {n, h, w, images.data(), df.data(), af.data(), valid.data()}; }
};

// Loads one pair: the gray image and its GT DF/AF (throws Error(Input) on a bad file).
Example load_pair(const Pair& p);

// `n` random examples, augmented: from `pairs`, or with probability `synthetic` an exactly
// labelled synthetic scene (synthetic.hpp) of side crop * max_upscale.
Batch random_batch(const std::vector<Pair>& pairs, int n, const AugmentOptions& opt, std::mt19937_64& rng,
                   double synthetic = 0);

// Deterministic validation batches: centre crops without augmentation, `per_batch` each.
std::vector<Batch> validation_batches(const std::vector<Pair>& pairs, int crop, int per_batch);

}  // namespace dlsd::train
