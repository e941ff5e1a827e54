// Shared batch helpers of the CLI: expanding INPUT arguments into image files, deterministic
// sharding, output naming with skip-existing, and a progress bar with rate and ETA.
#pragma once

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

namespace dlsd::cli {

// True for a path with an image extension (jpg jpeg png ppm pgm pbm bmp tif tiff webp pfm).
bool is_image_path(const std::string& path);

// Expands each input into image paths, sorted and de-duplicated:
//  - "-" (standard input) -> itself; it must then be the only input;
//  - a file with an image extension (jpg jpeg png ppm pgm pbm bmp tif tiff webp pfm) -> itself;
//  - a file that is not a regular file (a pipe) or that starts like an image (e.g. /dev/stdin
//    redirected from an image file) -> itself;
//  - a directory -> its image files (recursively when `recursive`);
//  - a pattern with * ? [ ] -> glob(3) matches;
//  - any other existing regular file -> a list file: one path per line (relative paths are taken
//    relative to the list file's folder; empty lines and lines starting with '#' skipped).
// Throws dlsd::Error(Input) for a missing input or when nothing is found.
std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs, bool recursive = false);

struct Shard {
  int index = 0;
  int count = 1;
};
// Environment lookup (std::getenv in production; tests pass their own). nullptr = unset.
using EnvLookup = std::function<const char*(const char*)>;
// Parses "I/N" (0 <= I < N), or "auto": this task's shard from the scheduler (docs/scale-out.md):
//  - a Slurm job array: index (SLURM_ARRAY_TASK_ID - MIN) / STEP, count SLURM_ARRAY_TASK_COUNT
//    or (MAX - MIN) / STEP + 1 (SLURM_ARRAY_TASK_MIN / _MAX / _STEP; MIN 0 and STEP 1 if unset);
//  - a Kubernetes Indexed Job: index JOB_COMPLETION_INDEX, count JOB_COMPLETIONS (which the Job
//    manifest sets to its spec.completions; Kubernetes does not export it itself).
// Throws dlsd::Error(Usage) if malformed, or for "auto" when neither scheduler's variables are set.
Shard parse_shard(
    const std::string& spec, const EnvLookup& env = [](const char* k) { return std::getenv(k); });
// Deterministic subset: the items whose position in the sorted list is = index mod count.
std::vector<std::string> apply_shard(const std::vector<std::string>& items, Shard s);

// out_dir/<stem><suffix>; when two inputs share a stem, the parent folder name is prefixed
// (a__b.json) so that outputs never collide within one batch.
std::vector<std::string> output_paths(const std::vector<std::string>& inputs, const std::string& out_dir,
                                      const std::string& suffix);

// Progress on stderr: a redrawn bar with rate and ETA on a terminal, one plain line per ~5 %
// otherwise (logs, CI); nothing at all when `quiet` (-q), terminal or not. Thread-compatible:
// call from one thread.
class Progress {
 public:
  Progress(std::string label, std::size_t total, bool quiet = false);
  void tick(std::size_t n = 1, bool failed = false);
  void finish();

 private:
  void draw(bool final);
  std::string label_;
  std::size_t total_, done_ = 0, failed_ = 0, last_plain_ = 0;
  std::size_t printed_ = std::size_t(-1);  // done_ of the last plain line (no duplicate final line)
  bool tty_, quiet_;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace dlsd::cli
