// VulkanBackend: weights packed once, and two slots, each with per input size a planned arena,
// texel views and a recorded command list that is resubmitted for every image of that size;
// forwards run synchronously (forward_tile) or two at a time (submit_tile / collect).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <optional>

#include "dlsd/error.hpp"
#include "dlsd/log.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"
#include "dlsd/vknet/backend.hpp"
#include "ops.hpp"
#include "program.hpp"
#include "tuning.hpp"

namespace dlsd::vknet {

namespace {

uint64_t align_up(uint64_t v, uint64_t a) {
  return (v + a - 1) / a * a;
}

// Packed weights of every layer in one device buffer, one texel view per segment (RGBA32F, or
// RGBA16F for a segment added with half = true: rounded to nearest even, net::float_to_half).
class WeightStore {
 public:
  size_t add(std::vector<float> data, bool half = false) {
    segments_.push_back({std::move(data), half});
    return segments_.size() - 1;
  }
  uint64_t bytes(uint64_t alignment) const {
    uint64_t off = 0;
    for (const auto& s : segments_) off = align_up(off, alignment) + s.bytes();
    return off;
  }
  void upload(const rt::Context& ctx, uint64_t alignment) {
    buffer_.emplace(ctx, bytes(alignment), rt::BufferKind::Device, "unet-weights");
    uint64_t off = 0;
    for (const auto& s : segments_) {
      off = align_up(off, alignment);
      if (s.half) {
        std::vector<uint16_t> h(s.data.size());
        for (size_t i = 0; i < h.size(); ++i) h[i] = net::float_to_half(s.data[i]);
        buffer_->upload(std::span<const uint16_t>(h), off);
      } else {
        buffer_->upload(std::span<const float>(s.data), off);
      }
      views_.emplace_back(ctx, *buffer_, off, s.bytes(),
                          s.half ? VK_FORMAT_R16G16B16A16_SFLOAT : VK_FORMAT_R32G32B32A32_SFLOAT);
      off += s.bytes();
    }
    segments_.clear();
  }
  const rt::TexelView& view(size_t i) const { return views_[i]; }
  uint64_t uploaded_bytes() const { return buffer_ ? buffer_->size() : 0; }

 private:
  struct Segment {
    std::vector<float> data;
    bool half = false;
    uint64_t bytes() const { return data.size() * (half ? 2 : 4); }
  };
  std::vector<Segment> segments_;
  std::optional<rt::Buffer> buffer_;
  std::vector<rt::TexelView> views_;  // declared after the buffer: destroyed first
};

uint64_t arena_alignment(const rt::DeviceInfo& d) {
  return std::max<uint64_t>(
      {256, d.limits.min_texel_offset_alignment, d.limits.min_storage_offset_alignment});
}

// The largest device-local heap (any heap when none is flagged device-local): the arena is one
// allocation, so it must fit in one heap. `limit` (VulkanOptions::heap_limit) caps it.
uint64_t largest_heap(const rt::DeviceInfo& d, uint64_t limit) {
  uint64_t any = 0, local = 0;
  for (const auto& h : d.heaps) {
    any = std::max(any, h.size);
    if (h.device_local) local = std::max(local, h.size);
  }
  const uint64_t heap = local ? local : any;
  return limit > 0 ? std::min(heap, limit) : heap;
}

// Device bytes of one forward at w x h besides the weights (arena + input + output buffers), and
// whether every tensor stays within the texel-view limit (fp16: and the storage-buffer limits,
// as fp16 tensors have no image-store path: whole outputs of the input and pool steps, at least
// two planes of a conv or upcat output per binding).
struct PassNeed {
  uint64_t bytes = 0, activations = 0;
  bool texels_ok = true;
};
PassNeed pass_need(const net::NetConfig& config, const rt::DeviceInfo& d, int w, int h, bool fp16) {
  const Program prog = build_program(config, w, h);
  const uint64_t tb = fp16 ? 8 : 16;
  PassNeed n;
  n.activations = plan_arena(prog, arena_alignment(d), tb).peak();
  n.bytes = n.activations + static_cast<uint64_t>(w) * static_cast<uint64_t>(h) * 12;
  for (const auto& t : prog.tensors)
    if (tensor_bytes(t.c4, t.w, t.h, tb) / tb > d.limits.max_texel_buffer_elements) n.texels_ok = false;
  if (fp16) {
    const uint64_t range = d.limits.max_storage_buffer_range, align = d.limits.min_storage_offset_alignment;
    for (const Step& s : prog.steps) {
      if (s.out < 0) continue;
      const auto& t = prog.tensors[static_cast<size_t>(s.out)];
      const uint64_t plane = static_cast<uint64_t>(t.w + 2) * static_cast<uint64_t>(t.h + 2) * tb;
      const bool whole = s.kind == StepKind::Input || s.kind == StepKind::Pool;
      if ((whole ? tensor_bytes(t.c4, t.w, t.h, tb) : 2 * plane + align) > range) n.texels_ok = false;
    }
  }
  return n;
}

std::string gib(uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f GiB", static_cast<double>(bytes) / 1073741824.0);
  return buf;
}

// Per input size: tensors in the arena and the forward pass recorded for one tile geometry.
struct SizedPass {
  int w = 0, h = 0;
  std::vector<DevTensor> tensors;
  std::vector<ConvVariant> conv_variant;  // per step of the program (Conv steps only)
  net::TileGeometry where;
  std::optional<rt::CommandList> cl;
};

// The buffers and the recorded pass of one forward in flight. With two, the host writes image
// k+1 into one slot and reads image k-1's fields from the other while image k runs.
struct Slot {
  std::optional<rt::Buffer> arena, image, output;  // device: activations, input, DF/AF
  std::optional<rt::Buffer> stage_in, stage_out;   // persistent staging (non-unified memory)
  std::unique_ptr<SizedPass> pass;                 // views into arena: released first
  bool busy = false;                               // submitted, not yet finished
  int64_t upload_ns[2] = {0, 0};                   // host steady clock, the latest forward
  // The device bytes memory_need counts: arena, input and output buffers.
  uint64_t held() const {
    return (arena ? arena->size() : 0) + (image ? image->size() : 0) + (output ? output->size() : 0);
  }
  void release() {
    pass.reset();
    stage_in.reset();
    stage_out.reset();
    image.reset();
    output.reset();
    arena.reset();
  }
};

// A submitted forward: its slot while it runs, its result once finished before collect().
struct Job {
  int slot = -1;
  std::optional<net::ForwardResult> done;
};

constexpr int kSlots = 2;

class VulkanBackend final : public net::Backend {
 public:
  VulkanBackend(const net::Weights& w, const VulkanOptions& o)
      : config_(w.config),
        conv_variant_(static_cast<ConvVariant>(o.conv_variant)),
        heap_limit_(o.heap_limit),
        tuning_(o.tuning) {
    net::validate_weights(w, "vulkan backend");
    if (o.conv_variant < -1 || o.conv_variant >= kConvVariants)
      fail(ErrorKind::Usage, "VulkanOptions::conv_variant: no variant " + std::to_string(o.conv_variant));
    rt::ContextOptions co;
    co.device = o.device;
    co.validation = o.validation;
    co.sync_validation = o.sync_validation;
    co.validation_log = o.validation_log;
    co.force_staging = o.force_staging;
    ctx_.emplace(co);
    const auto& info = ctx_->info();
    fp16_ = resolve_precision(o.precision, info) == Precision::Fp16;
    if (o.verbose) {
      log_parts(LogLevel::Info, "deeplsd: Vulkan device [", info.index, "] ", info.name, " (",
                info.type_name(), "), ", fp16_ ? "fp16" : "fp32", " storage");
      if (info.is_cpu())
        log_parts(LogLevel::Warning, "deeplsd: note: ", info.name,
                  " is a CPU implementation of Vulkan (much slower than a GPU)");
    }
    kernels_.emplace(*ctx_, fp16_);
    if (tuning_ == Tuning::Auto) tuning_ = info.is_cpu() ? Tuning::Auto : Tuning::Cached;
    tuning_cache_.emplace(tuning_file(o.tuning_cache, info, fp16_), tuning_key(info, fp16_));
    std::string why;
    if (tuning_ != Tuning::Off && !tuning_cache_->load(&why) && o.verbose && !o.tuning_cache.empty())
      log_parts(LogLevel::Warning, "deeplsd: tuning cache not used: ", why);
    verbose_ = o.verbose;
    // The pipelines a forward uses by default, created now so that a shader the driver rejects
    // fails here (the others, for very large inputs, are created when first recorded).
    kernels_->conv(conv_variant_ == ConvVariant::Auto ? ConvVariant::Flat8x3c4Ssbo : conv_variant_);
    if (conv_variant_ == ConvVariant::Auto) kernels_->conv(ConvVariant::Flat8x3c4In1);
    kernels_->pool(1);
    kernels_->upcat(1);
    kernels_->input(1);
    kernels_->heads();
    convs_ = conv_specs(config_);
    for (const auto& c : convs_) {
      const BnParams bn{&w.at(c.bn + ".weight"), &w.at(c.bn + ".bias"), &w.at(c.bn + ".running_mean"),
                        &w.at(c.bn + ".running_var")};
      wseg_.push_back(weights_.add(pack_conv3x3(w.at(c.conv + ".weight"), c.in_map, c.cin4), fp16_));
      eseg_.push_back(weights_.add(pack_epilogue(w.at(c.conv + ".bias"), &bn, c.cout)));
    }
    heads_seg_ = weights_.add(pack_heads(w.at("df_head.6.weight"), w.at("df_head.6.bias"),
                                         w.at("angle_head.6.weight"), w.at("angle_head.6.bias")));
    weights_.upload(*ctx_, arena_alignment(info));
    name_ = "vulkan:" + info.name + (fp16_ ? " (fp16)" : "");
  }

  std::string name() const override { return name_; }
  const net::NetConfig& config() const override { return config_; }

  net::Fields forward_tile(ImageView<const float> img, const net::TileGeometry& where) override {
    return finish(start(img, where)).fields;
  }
  void submit_tile(ImageView<const float> img, const net::TileGeometry& where) override {
    jobs_.push_back({start(img, where), std::nullopt});
  }
  net::ForwardResult collect() override {
    if (jobs_.empty()) fail(ErrorKind::Internal, "vulkan backend: collect() without a submitted forward");
    Job j = std::move(jobs_.front());
    jobs_.pop_front();
    return j.done ? std::move(*j.done) : finish(j.slot);
  }
  std::size_t pending() const override { return jobs_.size(); }
  int max_in_flight() const override { return kSlots; }
  void set_memory_budget(uint64_t bytes) override { budget_ = bytes; }
  uint64_t memory_held() const override {
    uint64_t sum = 0;
    for (const Slot& s : slots_) sum += s.held();
    return sum;
  }

  uint64_t memory_need(int w, int h) const override {
    const PassNeed need = pass_need(config_, ctx_->info(), w, h, fp16_);
    return need.texels_ok ? need.bytes : UINT64_MAX;
  }
  uint64_t default_memory_budget() const override {
    const uint64_t heap = largest_heap(ctx_->info(), heap_limit_), weights = weights_.uploaded_bytes();
    return heap == 0 ? 0 : heap > weights ? heap - weights : 1;  // no heap reported: unlimited
  }

  std::vector<net::LayerTime> last_stages() const override { return stages_; }
  std::vector<net::LayerTime> last_timings() const override { return timings_; }

 private:
  // Starts a forward in a free slot: pixels go straight into mapped memory (the slot's input
  // buffer on unified memory, else its staging buffer, which the recorded list copies from
  // first), then one submission: no per-image allocation or wait.
  int start(ImageView<const float> img, const net::TileGeometry& where) {
    if (img.empty()) fail(ErrorKind::Usage, "network input image is empty");
    // Sized first: an input too large for the device fails before its pixels are read.
    const PassNeed need = check_fits(img.width, img.height);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        if (!std::isfinite(img(x, y)))
          fail(ErrorKind::Input,
               "network input pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") is not finite");
    const int s = acquire(img.width, img.height, need);
    Slot& sl = slots_[static_cast<size_t>(s)];
    if (!sl.pass || sl.pass->w != img.width || sl.pass->h != img.height) prepare(sl, img.width, img.height);
    if (!sl.pass->cl || sl.pass->where != where) record(sl, where);
    sl.upload_ns[0] = steady_now_ns();
    auto* in = reinterpret_cast<float*>((sl.stage_in ? *sl.stage_in : *sl.image).data());
    for (int y = 0; y < img.height; ++y)
      std::copy(img.row(y), img.row(y) + img.width, in + static_cast<std::ptrdiff_t>(y) * img.width);
    sl.upload_ns[1] = steady_now_ns();
    sl.pass->cl->submit();
    sl.busy = true;
    return s;
  }

  // Waits for slot s and reads its fields from mapped memory (the output buffer, or the staging
  // buffer the list copied it to); the timeline places the GPU timestamps on the host clock.
  net::ForwardResult finish(int s) {
    Slot& sl = slots_[static_cast<size_t>(s)];
    SizedPass& p = *sl.pass;
    const int64_t t_wait = steady_now_ns();
    sl.busy = false;
    p.cl->wait();
    const int64_t t_done = steady_now_ns();
    net::ForwardResult r;
    const size_t n = static_cast<size_t>(p.w) * static_cast<size_t>(p.h);
    r.fields = {Image<float>(p.w, p.h), Image<float>(p.w, p.h)};
    const auto* out = reinterpret_cast<const float*>((sl.stage_out ? *sl.stage_out : *sl.output).data());
    std::copy(out, out + n, r.fields.df.data());
    std::copy(out + n, out + 2 * n, r.fields.af.data());
    const int64_t t_read = steady_now_ns();
    auto ms = [](int64_t a, int64_t b) { return static_cast<double>(b - a) * 1e-6; };
    r.stages = {{"upload", ms(sl.upload_ns[0], sl.upload_ns[1])}, {"unet", ms(sl.upload_ns[1], t_done)}};
    r.timeline = {{"upload", sl.upload_ns[0], sl.upload_ns[1]}, {"wait", t_wait, t_done}};
    double gpu_ms = 0, copy_ms = 0;
    int64_t begin = INT64_MAX, end = INT64_MIN;
    timings_.clear();
    for (const auto& t : p.cl->timings()) {
      timings_.push_back({t.label, t.ms});
      if (t.label == "upload" || t.label == "download") {
        copy_ms += t.ms;
        r.timeline.push_back({"gpu:" + t.label, t.begin_ns, t.end_ns});
        continue;
      }
      gpu_ms += t.ms;
      begin = std::min(begin, t.begin_ns);
      end = std::max(end, t.end_ns);
    }
    if (begin <= end) {
      r.stages.push_back({"unet-gpu", gpu_ms});
      r.timeline.push_back({"gpu:unet", begin, end});
    }
    if (sl.stage_in && begin <= end) r.stages.push_back({"copies-gpu", copy_ms});
    r.stages.push_back({"download", ms(t_done, t_read)});
    r.timeline.push_back({"download", t_done, t_read});
    stages_ = r.stages;
    return r;
  }

  // The device bytes of a w x h forward; throws Error(Device) when the device cannot hold it.
  PassNeed check_fits(int w, int h) const {
    const uint64_t budget = default_memory_budget();
    const PassNeed need = pass_need(config_, ctx_->info(), w, h, fp16_);
    if (need.texels_ok && (budget == 0 || need.bytes <= budget)) return need;
    std::string msg = "vulkan: a " + std::to_string(w) + "x" + std::to_string(h) + " input needs " +
                      gib(need.bytes) + " of device memory (" + gib(need.activations) + " of activations)";
    if (budget > 0 && need.bytes > budget)
      msg += ", more than the " + gib(budget) + " left in the largest heap of " + ctx_->info().name;
    if (!need.texels_ok)
      msg += std::string(need.bytes > budget ? " and" : ",") +
             " a tensor larger than the device's maxTexelBufferElements = " +
             std::to_string(ctx_->info().limits.max_texel_buffer_elements);
    fail(ErrorKind::Device, msg + "; run it in tiles (net::plan_tiles)");
  }

  // A free slot for a w x h forward, preferring one already planned for that size, then one
  // whose buffers hold it; when every slot is busy the oldest job finishes first (its fields wait
  // for collect()). The memory budget covers all slots together: when this forward's buffers and
  // the other slots' do not fit it, the others finish and free their buffers, and this forward
  // runs alone (no overlap, but never more memory than the tile planner was given).
  int acquire(int w, int h, const PassNeed& need) {
    bool all_busy = true;
    for (const Slot& s : slots_) all_busy = all_busy && s.busy;
    if (all_busy)
      for (Job& j : jobs_)
        if (!j.done) {
          j.done = finish(j.slot);
          break;
        }
    int best = -1, best_rank = -1;
    for (int i = 0; i < kSlots; ++i) {
      const Slot& s = slots_[static_cast<size_t>(i)];
      if (s.busy) continue;
      const int rank = s.pass && s.pass->w == w && s.pass->h == h ? 2 : s.held() >= need.bytes ? 1 : 0;
      if (rank > best_rank) best = i, best_rank = rank;
    }
    const Slot& chosen = slots_[static_cast<size_t>(best)];
    const uint64_t io = static_cast<uint64_t>(w) * static_cast<uint64_t>(h) * 4;
    auto size_of = [](const std::optional<rt::Buffer>& b) -> uint64_t { return b ? b->size() : 0; };
    // The chosen slot's buffers only grow (prepare): what it holds once sized for this forward.
    const uint64_t after = std::max(size_of(chosen.arena), need.activations) +
                           std::max(size_of(chosen.image), io) + std::max(size_of(chosen.output), 2 * io);
    uint64_t others = 0;
    for (int i = 0; i < kSlots; ++i)
      if (i != best) others += slots_[static_cast<size_t>(i)].held();
    const uint64_t budget = budget_ ? budget_ : default_memory_budget();
    if (others > 0 && budget > 0 && after + others > budget)
      for (int i = 0; i < kSlots; ++i) {
        if (i == best) continue;
        for (Job& j : jobs_)
          if (!j.done && j.slot == i) j.done = finish(i);
        slots_[static_cast<size_t>(i)].release();
      }
    return best;
  }

  // Tensors for a w x h input in the slot's arena, which only grows (memory is obtained once for
  // a batch of one size, and for every tile of a tiled image).
  void prepare(Slot& sl, int w, int h) {
    sl.pass.reset();
    const Program prog = build_program(config_, w, h);
    const MemoryPlan plan = plan_arena(prog, arena_alignment(ctx_->info()), kernels_->texel_bytes());
    const uint64_t io = static_cast<uint64_t>(w) * static_cast<uint64_t>(h) * 4;
    if (!sl.arena || sl.arena->size() < plan.peak()) {
      sl.arena.reset();
      sl.arena.emplace(*ctx_, plan.peak(), rt::BufferKind::Device, "unet-activations");
    }
    if (!sl.image || sl.image->size() < io) {
      sl.stage_in.reset();
      sl.stage_out.reset();
      sl.image.reset();
      sl.output.reset();
      sl.image.emplace(*ctx_, io, rt::BufferKind::Device, "unet-input");
      sl.output.emplace(*ctx_, io * 2, rt::BufferKind::Device, "unet-output");
      // Not host-visible (discrete GPUs): persistent staging buffers, copied within the list.
      if (!sl.image->mapped() || !sl.output->mapped()) {
        sl.stage_in.emplace(*ctx_, io, rt::BufferKind::Staging, "unet-input-staging");
        sl.stage_out.emplace(*ctx_, io * 2, rt::BufferKind::Staging, "unet-output-staging");
      }
    }
    auto p = std::make_unique<SizedPass>();
    p->w = w;
    p->h = h;
    for (size_t t = 0; t < prog.tensors.size(); ++t) {
      const auto& ts = prog.tensors[t];
      p->tensors.push_back(
          make_tensor(*ctx_, *sl.arena, plan.offset(static_cast<int>(t)), ts.c4, ts.w, ts.h, fp16_));
    }
    choose_variants(*p, prog);
    sl.pass = std::move(p);
  }

  ConvParams conv_params(const Step& s, ConvVariant v) const {
    const auto ci = static_cast<size_t>(s.conv);
    return {&weights_.view(wseg_[ci]),
            &weights_.view(eseg_[ci]),
            convs_[ci].cin4,
            convs_[ci].cout4,
            true,
            v,
            convs_[ci].cin};
  }

  // The conv shader of every Conv step: the forced variant, the tuning cache's choice, a new
  // timing (Cached / Retune, then the cache is rewritten), or the built-in choice (Auto).
  void choose_variants(SizedPass& p, const Program& prog) {
    p.conv_variant.assign(prog.steps.size(), conv_variant_);
    if (conv_variant_ != ConvVariant::Auto || tuning_ == Tuning::Off) return;
    bool changed = false;
    for (size_t i = 0; i < prog.steps.size(); ++i) {
      const Step& s = prog.steps[i];
      if (s.kind != StepKind::Conv) continue;
      const DevTensor &in = p.tensors[static_cast<size_t>(s.in[0])],
                      &out = p.tensors[static_cast<size_t>(s.out)];
      const ConvParams cp = conv_params(s, ConvVariant::Auto);
      const ConvShape shape{cp.cin, cp.cin4, cp.cout4, in.w, in.h};
      const TuneEntry* e = tuning_cache_->find(shape);
      const bool fresh = std::find(retuned_.begin(), retuned_.end(), shape) != retuned_.end();
      if ((!e && tuning_ != Tuning::Auto) || (tuning_ == Tuning::Retune && !fresh)) {
        TuneEntry t = tune_conv(*ctx_, *kernels_, in, out, cp, 3);
        if (t.variant == ConvVariant::Auto) continue;  // nothing to time (outputs too large)
        if (verbose_)
          log_parts(LogLevel::Info, "deeplsd: tuned ", s.label, " (", in.w, "x", in.h,
                    "): ", conv_variant_name(t.variant));
        tuning_cache_->put(std::move(t));
        retuned_.push_back(shape);
        changed = true;
        e = tuning_cache_->find(shape);
      }
      if (e) p.conv_variant[i] = e->variant;
    }
    if (changed) tuning_cache_->save();
  }

  // The slot's command list for its size and the tile `where` (only the upcats depend on it).
  void record(Slot& sl, const net::TileGeometry& where) {
    SizedPass& p = *sl.pass;
    p.cl.reset();
    p.cl.emplace(*ctx_);
    p.where = where;
    const Program prog = build_program(config_, p.w, p.h);
    const Kernels& k = *kernels_;
    auto T = [&](int id) -> const DevTensor& { return p.tensors[static_cast<size_t>(id)]; };
    const uint64_t io = static_cast<uint64_t>(p.w) * static_cast<uint64_t>(p.h) * 4;
    if (sl.stage_in) p.cl->copy(*sl.stage_in, 0, *sl.image, 0, io, "upload");
    for (size_t si = 0; si < prog.steps.size(); ++si) {
      const Step& s = prog.steps[si];
      switch (s.kind) {
        case StepKind::Input:
          record_input(*p.cl, k, *sl.image, T(s.out));
          break;
        case StepKind::Conv:
          record_conv(*p.cl, k, T(s.in[0]), T(s.out), conv_params(s, p.conv_variant[si]), s.label);
          break;
        case StepKind::Pool:
          record_pool(*p.cl, k, T(s.in[0]), T(s.out), s.label);
          break;
        case StepKind::Upcat:
          record_upcat(*p.cl, k, T(s.in[0]), T(s.in[1]), T(s.out), UpcatGeometry::at_level(s.level, where),
                       s.label);
          break;
        case StepKind::Heads:
          record_heads(*p.cl, k, T(s.in[0]), T(s.in[1]), weights_.view(heads_seg_), *sl.output, config_.r);
          break;
      }
    }
    if (sl.stage_out) p.cl->copy(*sl.output, 0, *sl.stage_out, 0, 2 * io, "download");
  }

  net::NetConfig config_;
  ConvVariant conv_variant_;
  bool fp16_ = false;
  std::string name_;
  // Declaration order: the context first, so everything below is released before it.
  std::optional<rt::Context> ctx_;
  std::optional<Kernels> kernels_;
  std::vector<ConvSpec> convs_;
  WeightStore weights_;
  std::vector<size_t> wseg_, eseg_;
  size_t heads_seg_ = 0;
  uint64_t heap_limit_ = 0;
  Tuning tuning_;
  bool verbose_ = false;
  std::optional<TuningCache> tuning_cache_;
  std::vector<ConvShape> retuned_;                // shapes timed by this backend
  std::array<Slot, kSlots> slots_;                // after ctx_: released before it
  std::deque<Job> jobs_;                          // submitted, not collected (oldest first)
  uint64_t budget_ = 0;                           // set_memory_budget (0 = the default)
  std::vector<net::LayerTime> stages_, timings_;  // of the last finished forward
};

}  // namespace

const char* precision_name(Precision p) {
  return p == Precision::Fp32 ? "fp32" : p == Precision::Fp16 ? "fp16" : "auto";
}

Precision resolve_precision(Precision p, const rt::DeviceInfo& d) {
  if (p == Precision::Fp16 && !d.storage_16bit)
    fail(ErrorKind::Device, "fp16 storage needs storageBuffer16BitAccess and RGBA16F texel buffers, which " +
                                d.name + " does not offer");
  if (p != Precision::Auto) return p;
  return d.storage_16bit && !d.is_cpu() ? Precision::Fp16 : Precision::Fp32;
}

std::unique_ptr<net::Backend> make_vulkan_backend(const net::Weights& w, const VulkanOptions& options) {
  return std::make_unique<VulkanBackend>(w, options);
}

std::unique_ptr<net::Backend> make_vulkan_backend(const net::Weights& w, const std::string& device,
                                                  bool verbose) {
  VulkanOptions o;
  o.device = device;
  o.verbose = verbose;
  return make_vulkan_backend(w, o);
}

bool has_gpu_device() {
  try {
    for (const auto& d : rt::list_devices())
      if (d.has_compute_queue && !d.is_cpu()) return true;
  } catch (const Error&) {
  }
  return false;
}

MemoryReport plan_memory(const net::NetConfig& config, int width, int height) {
  const Program prog = build_program(config, width, height);
  const MemoryPlan plan = plan_arena(prog, 256);
  MemoryReport r;
  r.activations = plan.peak();
  r.activations_no_reuse = plan.total();
  WeightStore ws;
  for (const auto& c : conv_specs(config)) {
    ws.add(std::vector<float>(static_cast<size_t>((c.cout + 7) / 8) * c.cin4 * 72 * 4));
    ws.add(std::vector<float>(static_cast<size_t>((c.cout + 7) / 8) * 24));
  }
  r.weights = ws.bytes(256);
  r.io = static_cast<uint64_t>(width) * height * 12;
  return r;
}

std::vector<std::pair<std::string, double>> layer_flops(const net::NetConfig& config, int width, int height) {
  const Program prog = build_program(config, width, height);
  const auto convs = conv_specs(config);
  std::vector<std::pair<std::string, double>> out;
  for (const Step& s : prog.steps) {
    if (s.kind != StepKind::Conv) continue;
    const auto& c = convs[static_cast<size_t>(s.conv)];
    const auto& t = prog.tensors[static_cast<size_t>(s.out)];
    out.emplace_back(s.label, 2.0 * 9.0 * c.cin * c.cout * t.w * t.h);
  }
  out.emplace_back("heads.1x1+transforms", 2.0 * 2.0 * net::kHeadWidth * width * height);
  return out;
}

}  // namespace dlsd::vknet
