#include "program.hpp"

#include <algorithm>

#include "dlsd/error.hpp"
#include "pack.hpp"

namespace dlsd::vknet {

std::vector<ConvSpec> conv_specs(const net::NetConfig& config) {
  const auto blocks = net::architecture(config);
  std::vector<ConvSpec> out;
  for (const auto& s : blocks) {
    std::vector<int> map = identity_map(s.cin);
    int cin4 = c4_of(s.cin);
    if (s.input == net::BlockInput::UpCat) {  // cat([up(from), skip]), each part padded to 4 channels
      const int c_up = blocks[size_t(s.from)].cout, c_skip = blocks[size_t(s.skip)].cout;
      if (c_up + c_skip != s.cin) fail(ErrorKind::Internal, "conv_specs: concat widths of " + s.prefix);
      map = concat_map(c_up, c_skip);
      cin4 = c4_of(c_up) + c4_of(c_skip);
    }
    out.push_back({s.prefix + ".0", s.prefix + ".2", s.cin, s.cmid, map, cin4, c4_of(s.cmid)});
    out.push_back({s.prefix + ".3", s.prefix + ".5", s.cmid, s.cout, identity_map(s.cmid), c4_of(s.cmid),
                   c4_of(s.cout)});
  }
  return out;
}

Program build_program(const net::NetConfig& config, int width, int height) {
  net::check_input_size(config, width, height);
  const auto blocks = net::architecture(config);
  const auto convs = conv_specs(config);
  Program p;
  auto tensor = [&](int c4, int w, int h) {
    p.tensors.push_back({c4, w, h});
    return static_cast<int>(p.tensors.size()) - 1;
  };
  auto step = [&](StepKind k, std::vector<int> in, int out, int conv, std::string label) {
    p.steps.push_back({k, std::move(in), out, conv, std::move(label)});
  };
  int ci = 0;  // next conv: conv_specs holds two per block, in block order
  auto conv_step = [&](int in) {
    const ConvSpec& c = convs[static_cast<size_t>(ci)];
    const int out =
        tensor(c.cout4, p.tensors[static_cast<size_t>(in)].w, p.tensors[static_cast<size_t>(in)].h);
    step(StepKind::Conv, {in}, out, ci, c.conv);
    ++ci;
    return out;
  };
  const int x = tensor(1, width, height);
  step(StepKind::Input, {}, x, -1, "input");
  // The blocks of net::architecture(), each reading what its spec says; one Heads step writes both
  // fields from the heads' last conv outputs.
  std::vector<int> out(blocks.size(), -1);
  int df = -1, af = -1;
  for (size_t b = 0; b < blocks.size(); ++b) {
    const net::BlockSpec& s = blocks[b];
    int in = s.from >= 0 ? out[static_cast<size_t>(s.from)] : x;
    if (s.input == net::BlockInput::Pool) {
      const auto& t = p.tensors[static_cast<size_t>(in)];
      const int pooled = tensor(t.c4, t.w / 2, t.h / 2);
      step(StepKind::Pool, {in}, pooled, -1, "backbone.pool" + std::to_string(s.level));
      in = pooled;
    } else if (s.input == net::BlockInput::UpCat) {
      const int skip = out[static_cast<size_t>(s.skip)];
      const auto& dt = p.tensors[static_cast<size_t>(in)];
      const auto& st = p.tensors[static_cast<size_t>(skip)];
      const int cat = tensor(dt.c4 + st.c4, st.w, st.h);
      step(StepKind::Upcat, {in, skip}, cat, -1, "backbone.upcat" + std::to_string(s.level + 1));
      p.steps.back().level = s.level;
      in = cat;
    }
    out[b] = conv_step(conv_step(in));
    if (s.output == net::HeadOutput::DistanceField) df = out[b];
    if (s.output == net::HeadOutput::AngleField) af = out[b];
  }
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
