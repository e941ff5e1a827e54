// VulkanBackend: weights packed once, and per input size a planned arena, texel views and a
// recorded command list that is resubmitted for every image of that size.
#include <cmath>
#include <iostream>
#include <optional>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/vknet/backend.hpp"
#include "ops.hpp"
#include "program.hpp"

namespace dlsd::vknet {

namespace {

uint64_t align_up(uint64_t v, uint64_t a) {
  return (v + a - 1) / a * a;
}

// Packed weights of every layer in one device buffer, one texel view per segment.
class WeightStore {
 public:
  size_t add(std::vector<float> data) {
    segments_.push_back(std::move(data));
    return segments_.size() - 1;
  }
  uint64_t bytes(uint64_t alignment) const {
    uint64_t off = 0;
    for (const auto& s : segments_) off = align_up(off, alignment) + s.size() * 4;
    return off;
  }
  void upload(const rt::Context& ctx, uint64_t alignment) {
    buffer_.emplace(ctx, bytes(alignment), rt::BufferKind::Device, "unet-weights");
    uint64_t off = 0;
    for (const auto& s : segments_) {
      off = align_up(off, alignment);
      buffer_->upload(std::span<const float>(s), off);
      views_.emplace_back(ctx, *buffer_, off, s.size() * 4);
      off += s.size() * 4;
    }
    segments_.clear();
  }
  const rt::TexelView& view(size_t i) const { return views_[i]; }

 private:
  std::vector<std::vector<float>> segments_;
  std::optional<rt::Buffer> buffer_;
  std::vector<rt::TexelView> views_;  // declared after the buffer: destroyed first
};

uint64_t arena_alignment(const rt::DeviceInfo& d) {
  return std::max<uint64_t>(
      {256, d.limits.min_texel_offset_alignment, d.limits.min_storage_offset_alignment});
}

// Per input size: arena, tensors, io buffers and the recorded forward pass.
struct SizedPass {
  int w = 0, h = 0;
  std::optional<rt::Buffer> arena, image, output;
  std::vector<DevTensor> tensors;
  std::optional<rt::CommandList> cl;
};

class VulkanBackend final : public net::Backend {
 public:
  VulkanBackend(const net::Weights& w, const VulkanOptions& o) : config_(w.config) {
    net::validate_weights(w, "vulkan backend");
    rt::ContextOptions co;
    co.device = o.device;
    co.validation = o.validation;
    co.validation_log = o.validation_log;
    ctx_.emplace(co);
    const auto& info = ctx_->info();
    if (o.verbose) {
      std::cerr << "deeplsd: Vulkan device [" << info.index << "] " << info.name << " (" << info.type_name()
                << ")\n";
      if (info.is_cpu())
        std::cerr << "deeplsd: note: " << info.name
                  << " is a CPU implementation of Vulkan (much slower than a GPU)\n";
    }
    kernels_.emplace(*ctx_);
    convs_ = conv_specs(config_);
    for (const auto& c : convs_) {
      const BnParams bn{&w.at(c.bn + ".weight"), &w.at(c.bn + ".bias"), &w.at(c.bn + ".running_mean"),
                        &w.at(c.bn + ".running_var")};
      wseg_.push_back(weights_.add(pack_conv3x3(w.at(c.conv + ".weight"), c.in_map, c.cin4)));
      eseg_.push_back(weights_.add(pack_epilogue(w.at(c.conv + ".bias"), &bn, c.cout)));
    }
    heads_seg_ = weights_.add(pack_heads(w.at("df_head.6.weight"), w.at("df_head.6.bias"),
                                         w.at("angle_head.6.weight"), w.at("angle_head.6.bias")));
    weights_.upload(*ctx_, arena_alignment(info));
    name_ = "vulkan:" + info.name;
  }

  std::string name() const override { return name_; }
  const net::NetConfig& config() const override { return config_; }

  net::Fields forward(ImageView<const float> img) override {
    if (img.empty()) fail(ErrorKind::Usage, "network input image is empty");
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x)
        if (!std::isfinite(img(x, y)))
          fail(ErrorKind::Input,
               "network input pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") is not finite");
    if (!pass_ || pass_->w != img.width || pass_->h != img.height) prepare(img.width, img.height);
    SizedPass& p = *pass_;
    const size_t n = static_cast<size_t>(p.w) * static_cast<size_t>(p.h);
    std::vector<float> staged(n);
    for (int y = 0; y < p.h; ++y)
      std::copy(img.row(y), img.row(y) + p.w, staged.begin() + static_cast<std::ptrdiff_t>(y) * p.w);
    p.image->upload(std::span<const float>(staged));
    p.cl->run();
    net::Fields f{Image<float>(p.w, p.h), Image<float>(p.w, p.h)};
    p.output->download(std::span<float>(f.df.data(), n), 0);
    p.output->download(std::span<float>(f.af.data(), n), n * 4);
    return f;
  }

  std::vector<net::LayerTime> last_timings() const override {
    std::vector<net::LayerTime> out;
    if (pass_ && pass_->cl)
      for (const auto& t : pass_->cl->timings()) out.push_back({t.label, t.ms});
    return out;
  }

 private:
  void prepare(int w, int h) {
    pass_.reset();  // frees the previous size's memory first
    const Program prog = build_program(config_, w, h);
    const rt::MemoryPlan plan = plan_arena(prog, arena_alignment(ctx_->info()));
    auto p = std::make_unique<SizedPass>();
    p->w = w;
    p->h = h;
    p->arena.emplace(*ctx_, plan.peak(), rt::BufferKind::Device, "unet-activations");
    p->image.emplace(*ctx_, static_cast<uint64_t>(w) * h * 4, rt::BufferKind::Device, "unet-input");
    p->output.emplace(*ctx_, static_cast<uint64_t>(w) * h * 8, rt::BufferKind::Device, "unet-output");
    for (size_t t = 0; t < prog.tensors.size(); ++t) {
      const auto& ts = prog.tensors[t];
      p->tensors.push_back(
          make_tensor(*ctx_, *p->arena, plan.offset(static_cast<int>(t)), ts.c4, ts.w, ts.h));
    }
    p->cl.emplace(*ctx_);
    const Kernels& k = *kernels_;
    auto T = [&](int id) -> const DevTensor& { return p->tensors[static_cast<size_t>(id)]; };
    for (const Step& s : prog.steps) {
      switch (s.kind) {
        case StepKind::Input:
          record_input(*p->cl, k, *p->image, T(s.out));
          break;
        case StepKind::Conv: {
          const auto ci = static_cast<size_t>(s.conv);
          const ConvParams cp{&weights_.view(wseg_[ci]), &weights_.view(eseg_[ci]), convs_[ci].cin4,
                              convs_[ci].cout4, true};
          record_conv(*p->cl, k, T(s.in[0]), T(s.out), cp, s.label);
          break;
        }
        case StepKind::Pool:
          record_pool(*p->cl, k, T(s.in[0]), T(s.out), s.label);
          break;
        case StepKind::Upcat:
          record_upcat(*p->cl, k, T(s.in[0]), T(s.in[1]), T(s.out), s.label);
          break;
        case StepKind::Heads:
          record_heads(*p->cl, k, T(s.in[0]), T(s.in[1]), weights_.view(heads_seg_), *p->output, config_.r);
          break;
      }
    }
    pass_ = std::move(p);
  }

  net::NetConfig config_;
  std::string name_;
  // Declaration order: the context first, so everything below is released before it.
  std::optional<rt::Context> ctx_;
  std::optional<Kernels> kernels_;
  std::vector<ConvSpec> convs_;
  WeightStore weights_;
  std::vector<size_t> wseg_, eseg_;
  size_t heads_seg_ = 0;
  std::unique_ptr<SizedPass> pass_;
};

}  // namespace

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
  const rt::MemoryPlan plan = plan_arena(prog, 256);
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
