// Eval-mode forward of the CPU engine with planned activation memory: the network as a list of
// steps over numbered tensors, each tensor alive from the step that writes it to the last one
// that reads it, packed into one arena (dlsd/memory_plan.hpp) as the Vulkan backend does.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "dlsd/error.hpp"
#include "dlsd/memory_plan.hpp"
#include "network.hpp"

namespace dlsd::cpu {

namespace {
// Scratch of one convolution call per thread (im2col band of conv.cpp, Winograd chunks), a
// generous bound: the bands are sized to ~2 MB, the chunks to a few hundred KB.
constexpr uint64_t kWorkspacePerThread = uint64_t(8) << 20;
constexpr uint64_t kAlign = 64;
// The heads (conv a -> conv b -> 1x1) run over bands of kHeadBand output rows, anchored on the
// whole image's rows, so their two 64-channel full-size tensors never exist: each band reads
// kHeadBand + 4 rows of the backbone output (two 3x3 convs need 2 rows of context a side).
constexpr int kHeadBand = 64;
constexpr int kHeadHalo = 2;
}  // namespace

struct UNet::InferProgram {
  enum class Op { Conv, Pool, UpCat, Head };
  struct Step {
    Op op;
    const ConvBn* conv = nullptr;  // Conv
    const Block* head = nullptr;   // Head: in = backbone output, out = -1 (df) or -2 (af), in2 = band scratch
    int in = -1, in2 = -1, out = -1;
    int level = 0;              // UpCat: the output's pyramid level
    const char* lap = nullptr;  // the block this step completes (Backend::last_timings)
    // Conv steps of the full-size tail (after the last upsampling to level 0): the 3x3 convs
    // between this output and the fields, heads included. A tile's kept core depends on this
    // output within that many pixels of it.
    int tail_depth = -1;
  };
  std::vector<Shape> tensors;  // id 0 = the input x (not in the arena)
  std::vector<Step> steps;
  MemoryPlan plan{kAlign};
};

UNet::InferProgram UNet::infer_program(int h, int w) const {
  InferProgram prog;
  auto tensor = [&](int c, int level) {
    prog.tensors.push_back({1, c, h >> level, w >> level});
    return int(prog.tensors.size()) - 1;
  };
  auto conv = [&](const ConvBn& L, int in, int level) {
    const int out = tensor(L.cout, level);
    prog.steps.push_back({InferProgram::Op::Conv, &L, nullptr, in, -1, out, level});
    return out;
  };
  // The blocks of net::architecture(), heads apart: they run over bands after the backbone.
  std::vector<int> out(arch_.size(), -1);
  int band_c = 0;  // channels of a head's band scratch: the input rows, conv a's and b's outputs
  const int x = tensor(1, 0);
  for (std::size_t i = 0; i < arch_.size(); ++i) {
    const net::BlockSpec& spec = arch_[i];
    const Block& B = blocks_[i];
    int in = spec.from >= 0 ? out[std::size_t(spec.from)] : x;
    if (spec.output != net::HeadOutput::None) {
      band_c = std::max(band_c, prog.tensors[std::size_t(in)].c + B.a.cout + B.b.cout);
      continue;
    }
    if (spec.input == net::BlockInput::Pool) {
      const int pooled = tensor(prog.tensors[std::size_t(in)].c, spec.level);
      prog.steps.push_back({InferProgram::Op::Pool, nullptr, nullptr, in, -1, pooled, spec.level});
      in = pooled;
    } else if (spec.input == net::BlockInput::UpCat) {
      const int skip = out[std::size_t(spec.skip)];
      // Concatenation order [upsampled decoder tensor, encoder skip] (facts 1.2).
      const int cat = tensor(prog.tensors[std::size_t(in)].c + prog.tensors[std::size_t(skip)].c, spec.level);
      prog.steps.push_back({InferProgram::Op::UpCat, nullptr, nullptr, in, skip, cat, spec.level});
      in = cat;
    }
    out[i] = conv(B.b, conv(B.a, in, spec.level), spec.level);
    prog.steps.back().lap = spec.name.c_str();
  }
  // The full-size tail: each conv after the last UpCat to level 0 sees the rest of the tail and
  // a head's two 3x3 convs after it.
  int last_up = -1;
  for (int i = 0; i < int(prog.steps.size()); ++i)
    if (prog.steps[std::size_t(i)].op == InferProgram::Op::UpCat && prog.steps[std::size_t(i)].level == 0)
      last_up = i;
  if (last_up >= 0) {
    int depth = 2;  // a head: conv a, conv b (then the 1x1)
    for (int i = int(prog.steps.size()) - 1; i > last_up; --i)
      if (prog.steps[std::size_t(i)].op == InferProgram::Op::Conv)
        prog.steps[std::size_t(i)].tail_depth = depth++;
  }
  // Band scratch of the heads, plus the 1x1's output.
  const int band_rows = std::min(h, kHeadBand + 2 * kHeadHalo), scratch = int(prog.tensors.size());
  prog.tensors.push_back({1, band_c + 1, band_rows, w});
  for (std::size_t i = 0; i < arch_.size(); ++i)
    if (arch_[i].output != net::HeadOutput::None) {
      const bool df = arch_[i].output == net::HeadOutput::DistanceField;
      prog.steps.push_back({InferProgram::Op::Head, nullptr, &blocks_[i], out[std::size_t(arch_[i].from)],
                            scratch, df ? -1 : -2, 0, arch_[i].name.c_str()});
    }
  // Lifetimes: from the writing step to the last reading step.
  std::vector<int> first(prog.tensors.size(), -1), last(prog.tensors.size(), -1);
  for (int s = 0; s < int(prog.steps.size()); ++s) {
    const auto& st = prog.steps[std::size_t(s)];
    if (st.out >= 0) first[std::size_t(st.out)] = s;
    for (int in : {st.in, st.in2})
      if (in >= 0) {
        if (first[std::size_t(in)] < 0) first[std::size_t(in)] = s;  // scratch: written and read here
        last[std::size_t(in)] = s;
      }
  }
  for (std::size_t i = 1; i < prog.tensors.size(); ++i)
    prog.plan.add(prog.tensors[i].numel() * sizeof(float), first[i], last[i]);
  prog.plan.solve();
  return prog;
}

void UNet::infer_conv(const ConvBn& L, const float* x, Shape xs, float* y, int origin_x, int origin_y) {
  // Eval BN as a per-channel affine after the ReLU (facts 1.5), folded into the epilogue.
  const std::size_t c = std::size_t(L.cout);
  std::vector<float> scale(c), shift(c);
  const float *g = p(L.gamma), *be = p(L.beta), *rm = p(L.rmean), *rv = p(L.rvar);
  for (std::size_t i = 0; i < c; ++i) {
    scale[i] = g[i] / std::sqrt(rv[i] + eps_);
    shift[i] = be[i] - rm[i] * scale[i];
  }
  ws_.origin_x = origin_x;
  ws_.origin_y = origin_y;
  conv3x3_forward(x, xs, p(L.w), p(L.b), L.cout, y, ws_, {true, scale.data(), shift.data()});
}

void UNet::head_bands(const Block& hd, const float* feat, Shape fs, float* scratch,
                      const net::TileGeometry& where, const Workspace::Window& keep, float* out, bool df) {
  const int H = fs.h, W = fs.w, cb = fs.c, ca = hd.a.cout, cbo = hd.b.cout;
  const std::size_t plane = std::size_t(H) * W;
  constexpr float kPi = std::numbers::pi_v<float>;
  const bool windowed = keep.x1 > 0;
  // Bands start on global multiples of kHeadBand, so a tile and the whole image cut alike.
  const int g0 = where.y0, first = g0 / kHeadBand * kHeadBand;
  for (int b0 = first; b0 < g0 + H; b0 += kHeadBand) {
    const int r0 = std::max(0, b0 - g0), r1 = std::min(H, b0 + kHeadBand - g0);
    if (windowed && (r1 <= keep.y0 || r0 >= keep.y1)) continue;  // no kept row in this band
    const int a0 = std::max(0, r0 - kHeadHalo), a1 = std::min(H, r1 + kHeadHalo), n = a1 - a0;
    const std::size_t bp = std::size_t(n) * W;
    float* in = scratch;
    float* mid = in + std::size_t(cb) * bp;
    float* hb = mid + std::size_t(ca) * bp;
    float* z = hb + std::size_t(cbo) * bp;
    for (int c = 0; c < cb; ++c) std::copy_n(feat + c * plane + std::size_t(a0) * W, bp, in + c * bp);
    // Rows of the band next to a band edge (not an image edge) see zero padding: they are the
    // halo, and only rows [r0, r1) are kept.
    // Within a kept window: conv a where conv b's kept columns read it, conv b on them.
    if (windowed) ws_.window = {keep.x0 - 1, 0, keep.x1 + 1, n};
    infer_conv(hd.a, in, {1, cb, n, W}, mid, where.x0, g0 + a0);
    if (windowed) ws_.window = {keep.x0, 0, keep.x1, n};
    infer_conv(hd.b, mid, {1, ca, n, W}, hb, where.x0, g0 + a0);
    ws_.window = {};
    conv1x1_forward(hb, {1, cbo, n, W}, p(hd.w1), p(hd.b1), 1, z);
    float* dst = out + std::size_t(r0) * W;
    const float* src = z + std::size_t(r0 - a0) * W;
    const std::size_t m = std::size_t(r1 - r0) * W;
    if (df)
      for (std::size_t i = 0; i < m; ++i) dst[i] = std::max(src[i], 0.f);  // df_norm (facts 1.3)
    else
      for (std::size_t i = 0; i < m; ++i) dst[i] = kPi * (1.f / (1.f + std::exp(-src[i])));  // pi * sigmoid
  }
}

uint64_t UNet::infer_bytes(int h, int w) const {
  return infer_program(h, w).plan.peak() + kWorkspacePerThread * uint64_t(threads_);
}

void UNet::infer(const float* x, int h, int w, const net::TileGeometry& where, float* df_norm,
                 float* line_level) {
  net::check_input_size(w_.config, w, h);
  const InferProgram prog = infer_program(h, w);
  ws_.keep_prepared = true;  // eval mode: weights fixed until weights_changed()
  char* base = reinterpret_cast<char*>(arena_.reserve(prog.plan.peak()));
  auto ptr = [&](int id) -> float* {
    return id == 0 ? const_cast<float*>(x) : reinterpret_cast<float*>(base + prog.plan.offset(id - 1));
  };
  timings_.clear();
  // A tile whose caller keeps only its core (forward_tiled): the full-size tail runs only where
  // the core depends on it, tail_depth pixels around it (the direct kernel's window; a tile of
  // 1525x942 around a 1333x750 core skips ~30 % of the tail, about half the network's work).
  // The heads' full-size convs must all take the direct kernel: the others ignore windows and
  // would read the unspecified pixels outside them.
  const std::size_t full_pixels = std::size_t(where.full_w) * std::size_t(where.full_h);
  const bool windowed = where.keep_w > 0 && where.keep_h > 0 && conv3x3_takes_direct(ws_, full_pixels);
  const Workspace::Window keep{where.keep_x0, where.keep_y0, where.keep_x0 + where.keep_w,
                               where.keep_y0 + where.keep_h};
  auto around = [&](int d) { return Workspace::Window{keep.x0 - d, keep.y0 - d, keep.x1 + d, keep.y1 + d}; };
  auto t0 = std::chrono::steady_clock::now();
  for (const auto& st : prog.steps) {
    const Shape& is = prog.tensors[std::size_t(st.in)];
    switch (st.op) {
      case InferProgram::Op::Conv:
        ws_.whole_pixels = std::size_t(where.full_w >> st.level) * std::size_t(where.full_h >> st.level);
        if (windowed && st.tail_depth >= 0) ws_.window = around(st.tail_depth);
        infer_conv(*st.conv, ptr(st.in), is, ptr(st.out), where.x0 >> st.level, where.y0 >> st.level);
        ws_.window = {};
        break;
      case InferProgram::Op::Pool:
        avgpool2_forward(ptr(st.in), is, ptr(st.out), threads_);
        break;
      case InferProgram::Op::UpCat: {
        const Shape& os = prog.tensors[std::size_t(st.out)];
        const Shape& ss = prog.tensors[std::size_t(st.in2)];
        upsample_bilinear_forward(ptr(st.in), is, net::upsample_taps(h, where.full_h, where.y0, st.level),
                                  net::upsample_taps(w, where.full_w, where.x0, st.level), ptr(st.out),
                                  std::size_t(os.c) * os.plane(), threads_);
        copy_channels(ptr(st.in2), ss, ptr(st.out), os.c, is.c);
        break;
      }
      case InferProgram::Op::Head:
        ws_.whole_pixels = std::size_t(where.full_w) * std::size_t(where.full_h);
        head_bands(*st.head, ptr(st.in), is, ptr(st.in2), where, windowed ? keep : Workspace::Window{},
                   st.out == -1 ? df_norm : line_level, st.out == -1);
        break;
    }
    if (st.lap) {  // per-block wall time; pooling and upsampling count in the block reading them
      const auto t1 = std::chrono::steady_clock::now();
      timings_.push_back({st.lap, std::chrono::duration<double, std::milli>(t1 - t0).count()});
      t0 = t1;
    }
  }
  ws_.origin_x = ws_.origin_y = 0;
  ws_.whole_pixels = 0;
}

}  // namespace dlsd::cpu
