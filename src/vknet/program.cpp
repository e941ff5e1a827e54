#include "program.hpp"

#include <algorithm>

#include "dlsd/error.hpp"
#include "pack.hpp"

namespace dlsd::vknet {

std::vector<ConvSpec> conv_specs(const net::NetConfig& config) {
  const auto blocks = net::architecture(config);
  // blocks: block1..4, deblock4..1, df_head, angle_head (architecture.hpp).
  if (blocks.size() != 10) fail(ErrorKind::Internal, "conv_specs: expected 10 blocks");
  std::vector<ConvSpec> out;
  for (size_t b = 0; b < blocks.size(); ++b) {
    const auto& s = blocks[b];
    std::vector<int> map = identity_map(s.cin);
    if (b >= 5 && b <= 7) {  // deblock3..1 read cat([up(previous decoder), encoder skip])
      const int c_up = blocks[b - 1].cout, c_skip = blocks[7 - b].cout;
      if (c_up + c_skip != s.cin) fail(ErrorKind::Internal, "conv_specs: concat widths of " + s.prefix);
      map = concat_map(c_up, c_skip);
    }
    const int cin4 = b >= 5 && b <= 7 ? c4_of(blocks[b - 1].cout) + c4_of(blocks[7 - b].cout) : c4_of(s.cin);
    out.push_back({s.prefix + ".0", s.prefix + ".2", s.cin, s.cmid, map, cin4, c4_of(s.cmid)});
    out.push_back({s.prefix + ".3", s.prefix + ".5", s.cmid, s.cout, identity_map(s.cmid), c4_of(s.cmid),
                   c4_of(s.cout)});
  }
  return out;
}

Program build_program(const net::NetConfig& config, int width, int height) {
  if (width < 8 || height < 8)
    fail(ErrorKind::Input, "network input " + std::to_string(width) + "x" + std::to_string(height) +
                               " is too small: the UNet needs at least 8x8 pixels (3 pooling steps)");
  const auto convs = conv_specs(config);
  Program p;
  auto tensor = [&](int c4, int w, int h) {
    p.tensors.push_back({c4, w, h});
    return static_cast<int>(p.tensors.size()) - 1;
  };
  auto step = [&](StepKind k, std::vector<int> in, int out, int conv, std::string label) {
    p.steps.push_back({k, std::move(in), out, conv, std::move(label)});
  };
  int ci = 0;  // next conv
  auto conv_step = [&](int in) {
    const ConvSpec& c = convs[static_cast<size_t>(ci)];
    const int out =
        tensor(c.cout4, p.tensors[static_cast<size_t>(in)].w, p.tensors[static_cast<size_t>(in)].h);
    step(StepKind::Conv, {in}, out, ci, c.conv);
    ++ci;
    return out;
  };
  int x = tensor(1, width, height);
  step(StepKind::Input, {}, x, -1, "input");
  int enc[4];
  for (int b = 0; b < 4; ++b) {
    if (b > 0) {
      const auto& t = p.tensors[static_cast<size_t>(x)];
      const int pooled = tensor(t.c4, t.w / 2, t.h / 2);
      step(StepKind::Pool, {x}, pooled, -1, "backbone.pool" + std::to_string(b));
      x = pooled;
    }
    enc[b] = x = conv_step(conv_step(x));
  }
  int d = conv_step(conv_step(enc[3]));  // deblock4
  for (int b = 2; b >= 0; --b) {         // deblock3..1
    const auto& dt = p.tensors[static_cast<size_t>(d)];
    const auto& st = p.tensors[static_cast<size_t>(enc[b])];
    const int cat = tensor(dt.c4 + st.c4, st.w, st.h);
    step(StepKind::Upcat, {d, enc[b]}, cat, -1, "backbone.upcat" + std::to_string(b + 1));
    p.steps.back().level = b;
    d = conv_step(conv_step(cat));
  }
  const int df = conv_step(conv_step(d));
  const int af = conv_step(conv_step(d));
  step(StepKind::Heads, {df, af}, -1, -1, "heads");
  return p;
}

MemoryPlan plan_arena(const Program& p, uint64_t alignment, uint64_t texel_bytes) {
  std::vector<int> first(p.tensors.size(), -1), last(p.tensors.size(), -1);
  for (int s = 0; s < static_cast<int>(p.steps.size()); ++s) {
    const Step& st = p.steps[static_cast<size_t>(s)];
    if (st.out >= 0) first[static_cast<size_t>(st.out)] = s;
    for (int i : st.in) last[static_cast<size_t>(i)] = std::max(last[static_cast<size_t>(i)], s);
  }
  MemoryPlan plan(alignment);
  for (size_t t = 0; t < p.tensors.size(); ++t) {
    const auto& ts = p.tensors[t];
    std::string name = std::to_string(t);  // (operator+ on a literal trips GCC 12 -Wrestrict)
    plan.add(tensor_bytes(ts.c4, ts.w, ts.h, texel_bytes), first[t], std::max(first[t], last[t]),
             std::move(name));
  }
  plan.solve();
  return plan;
}

}  // namespace dlsd::vknet
