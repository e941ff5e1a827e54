// The DeepLSD network contract shared by every backend (Vulkan, fast CPU, naive reference) and by
// the trainer. Layer list and key names: ../shared/docs/deeplsd-facts.md sections 1 and 2.
//
// Owners: the net module (src/net) implements weights I/O, the naive reference and the Vulkan
// backend; the CPU engine (src/cpu) implements a fast CPU backend of the same interface.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "dlsd/fields.hpp"
#include "dlsd/image.hpp"
#include "dlsd/net/tiling.hpp"
#include "dlsd/timeline.hpp"

namespace dlsd::net {

// Encoder widths s = [s1, s2, s3, s4]; full = [64,128,256,512], tiny = [32,64,128,256]. The
// number of widths is the UNet's depth (DeepLSD's is 4; net::architecture takes any depth >= 2,
// the .dlsd format and the official checkpoints store 4). r = line neighbourhood (DF saturates at
// r px). head_width: inner width of both heads, 64 in DeepLSD whatever the encoder widths (facts
// 1.3; the .dlsd format stores no other); the CPU engine's training fixture uses 8.
struct NetConfig {
  std::vector<int> widths{64, 128, 256, 512};
  float r = 5.0f;
  int head_width = 64;

  static NetConfig full() { return {}; }
  static NetConfig tiny() { return {{32, 64, 128, 256}, 5.0f}; }
  bool is_tiny() const { return widths[0] == 32; }
  bool operator==(const NetConfig&) const = default;
};

// One tensor of the state_dict, named exactly as PyTorch names it (e.g.
// "backbone.block1.0.weight", "df_head.6.bias"), float32, row-major in PyTorch's shape order
// (conv weights [cout, cin, kh, kw]). num_batches_tracked is not stored.
struct Tensor {
  std::string name;
  std::vector<int64_t> shape;
  std::vector<float> data;
  int64_t numel() const {
    int64_t n = 1;
    for (auto s : shape) n *= s;
    return n;
  }
};

// All parameters and BatchNorm running statistics of one network, in state_dict order:
// every state_dict entry except the 20 num_batches_tracked scalars (124 tensors).
// The frame of the lines a network was trained on, i.e. where its DF puts a line: PixelCenter
// (this project's pseudo ground truth, `deeplsd gt`) or Pytlsd (DeepLSD's official checkpoints,
// trained on pytlsd's lines: +0.5 px, the top-left pixel corner at (0, 0); facts 3.3). Stored in
// the .dlsd header; the detector corrects for it so that its output is in pixel centres.
enum class LineFrame : uint32_t { PixelCenter = 0, Pytlsd = 1 };

struct Weights {
  NetConfig config;
  std::vector<Tensor> tensors;
  LineFrame frame = LineFrame::PixelCenter;

  const Tensor* find(const std::string& name) const {
    for (const auto& t : tensors)
      if (t.name == name) return &t;
    return nullptr;
  }
  // Throws dlsd::Error(Input) naming the key when absent.
  const Tensor& at(const std::string& name) const;
};

// The two output fields at the input's resolution (dlsd/fields.hpp).
using Fields = dlsd::Fields;

// Per-layer timing of one forward pass, for --timings / profiling output.
struct LayerTime {
  std::string name;
  double ms = 0;
};

// One forward collected from Backend::collect(): the fields, the stage split of last_stages(), and
// its timeline on the host's steady clock: host work ("upload", "wait", "download"; "unet" for a
// backend that computes on the host) and device work mapped from GPU timestamps ("gpu:upload",
// "gpu:unet", "gpu:download").
struct ForwardResult {
  Fields fields;
  std::vector<LayerTime> stages;
  std::vector<TimeSpan> timeline;
};

// Inference backend. Input: grayscale in [0, 1] (uint8 / 255), any H x W >= 8 (not only multiples
// of 8; below 8 the three floor-pools leave an empty tensor, as in PyTorch: reject with Error(Input)).
// A Backend is NOT thread-safe: use one per thread (they may share nothing mutable).
class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;  // e.g. "vulkan:llvmpipe", "cpu"
  virtual const NetConfig& config() const = 0;
  // The fields of one input, which is the tile `where` of a larger image (dlsd/net/tiling.hpp:
  // its upsampling then follows the whole image's geometry).
  virtual Fields forward_tile(ImageView<const float> input01, const TileGeometry& where) = 0;
  // The whole image in one forward.
  Fields forward(ImageView<const float> image01) {
    return forward_tile(image01, TileGeometry::whole(image01.width, image01.height));
  }
  // Bytes that a forward of a w x h input holds besides the weights (activations, workspaces,
  // staging); UINT64_MAX when the device cannot run that size at all. Tiling keeps it in budget.
  virtual uint64_t memory_need(int w, int h) const = 0;
  // The budget when the user sets none: the device's largest heap left after the weights for
  // Vulkan, a share of physical memory for the CPU engine (0 = unlimited).
  virtual uint64_t default_memory_budget() const = 0;
  // Gives the memory a forward keeps for the next one (activations, workspaces) back to the
  // system; the next forward obtains it again. For a caller with no next image (one image per
  // process), so that what runs after the network does not add to it.
  virtual void release_memory() {}
  // Timings of the last forward (may be empty).
  virtual std::vector<LayerTime> last_timings() const { return {}; }
  // Stage split of the last forward for throughput reports, e.g. "upload", "unet", "download"
  // (host timers) and "unet-gpu" (the sum of GPU timestamps); may be empty.
  virtual std::vector<LayerTime> last_stages() const { return {}; }

  // Asynchronous forwards, for batches (double buffering). submit_tile() starts the forward of
  // one input (its pixels are copied before it returns) and collect() returns the oldest forward
  // submitted and not yet collected, waiting for it: results come in submission order, and
  // forward_tile() may run in between without touching that queue. A device backend keeps up to
  // max_in_flight() forwards on the device, so the host can upload the next input and use the
  // previous fields while one runs; it finishes the oldest itself (keeping its fields for
  // collect()) when no slot is free or when memory is short. The defaults (CPU engines) run the
  // forward inside submit_tile().
  virtual void submit_tile(ImageView<const float> input01, const TileGeometry& where);
  void submit(ImageView<const float> image01) {
    submit_tile(image01, TileGeometry::whole(image01.width, image01.height));
  }
  virtual ForwardResult collect();
  virtual std::size_t pending() const { return done_.size(); }  // submitted, not collected
  virtual int max_in_flight() const { return 1; }
  // The device memory that all forwards in flight may hold together, in bytes (0 = the default
  // budget): the same budget the tile planner gives one forward, so a second forward runs beside
  // the first only while both fit. The detector passes its memory_limit.
  virtual void set_memory_budget(uint64_t bytes) { (void)bytes; }
  // Bytes that the forwards' buffers hold now besides the weights (all in-flight slots).
  virtual uint64_t memory_held() const { return 0; }

 private:
  std::deque<ForwardResult> done_;  // the default submit_tile's results
};

}  // namespace dlsd::net
