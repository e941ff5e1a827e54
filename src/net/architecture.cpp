#include "dlsd/net/architecture.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "dlsd/error.hpp"

namespace dlsd::net {

const Tensor& Weights::at(const std::string& name) const {
  if (const Tensor* t = find(name)) return *t;
  fail(ErrorKind::Input,
       "weights: tensor '" + name + "' is absent (" + std::to_string(tensors.size()) + " tensors present)");
}

std::vector<BlockSpec> architecture(const NetConfig& c) {
  const auto& s = c.widths;
  const int depth = int(s.size());
  using K = BlockKind;
  using In = BlockInput;
  std::vector<BlockSpec> out;
  auto add = [&](std::string prefix, std::string name, K kind, int cin, int cmid, int cout, int level,
                 In input, int from, int skip = -1, HeadOutput head = HeadOutput::None) {
    out.push_back(
        {std::move(prefix), std::move(name), kind, cin, cmid, cout, level, input, from, skip, head});
    return int(out.size()) - 1;
  };
  // Facts 1.2 (encoder and decoder tables): pooling sits between encoder blocks; the deepest
  // decoder block reads the deepest encoder block, the others cat([up(decoder), skip]).
  std::vector<int> enc(static_cast<size_t>(depth));
  for (int k = 0; k < depth; ++k) {
    const std::string n = "block" + std::to_string(k + 1);
    enc[size_t(k)] = add("backbone." + n, n, K::Encoder, k ? s[size_t(k - 1)] : 1, s[size_t(k)], s[size_t(k)],
                         k, k ? In::Pool : In::Image, k ? enc[size_t(k - 1)] : -1);
  }
  int d = enc.back();
  for (int k = depth - 1; k >= 0; --k) {
    const std::string n = "deblock" + std::to_string(k + 1);
    const int below = std::max(k - 1, 0), cin = k == depth - 1 ? s[size_t(k)] : 2 * s[size_t(k)];
    const int cmid = k == depth - 1 ? s[size_t(below)] : s[size_t(k)];
    d = k == depth - 1 ? add("backbone." + n, n, K::Decoder, cin, cmid, s[size_t(below)], k, In::Direct, d)
                       : add("backbone." + n, n, K::Decoder, cin, cmid, s[size_t(below)], k, In::UpCat, d,
                             enc[size_t(k)]);
  }
  // Facts 1.3: two heads on the backbone output, inner width 64 in DeepLSD.
  const int hw = c.head_width;
  add("df_head", "df_head", K::Head, s[0], hw, hw, 0, In::Direct, d, -1, HeadOutput::DistanceField);
  add("angle_head", "angle_head", K::Head, s[0], hw, hw, 0, In::Direct, d, -1, HeadOutput::AngleField);
  return out;
}

int pool_count(const NetConfig& c) {
  return int(c.widths.size()) - 1;
}

int min_input_side(const NetConfig& c) {
  return 1 << pool_count(c);
}

void check_input_size(const NetConfig& c, int w, int h) {
  const int m = min_input_side(c);
  if (w < m || h < m)
    fail(ErrorKind::Input, "network input " + std::to_string(w) + "x" + std::to_string(h) +
                               " is too small: the UNet needs at least " + std::to_string(m) + "x" +
                               std::to_string(m) + " pixels (" + std::to_string(pool_count(c)) +
                               " pooling steps)");
}

namespace {

void add_conv(std::vector<TensorSpec>& out, const std::string& p, int cin, int cout, int k) {
  out.push_back({p + ".weight", {cout, cin, k, k}});
  out.push_back({p + ".bias", {cout}});
}

void add_bn(std::vector<TensorSpec>& out, const std::string& p, int c, bool nbt) {
  for (const char* s : {".weight", ".bias", ".running_mean", ".running_var"}) out.push_back({p + s, {c}});
  if (nbt) out.push_back({p + ".num_batches_tracked", {}});
}

}  // namespace

std::vector<TensorSpec> expected_tensors(const NetConfig& config, bool with_nbt) {
  std::vector<TensorSpec> out;
  for (const auto& b : architecture(config)) {
    add_conv(out, b.prefix + ".0", b.cin, b.cmid, 3);
    add_bn(out, b.prefix + ".2", b.cmid, with_nbt);
    add_conv(out, b.prefix + ".3", b.cmid, b.cout, 3);
    add_bn(out, b.prefix + ".5", b.cout, with_nbt);
    if (b.kind == BlockKind::Head) add_conv(out, b.prefix + ".6", b.cout, 1, 1);
  }
  return out;
}

int64_t parameter_count(const NetConfig& config) {
  int64_t n = 0;
  for (const auto& t : expected_tensors(config))
    if (!t.name.ends_with(".running_mean") && !t.name.ends_with(".running_var")) n += t.numel();
  return n;
}

void validate_config(const NetConfig& c) {
  if (c.widths.size() < 2 || c.widths.size() > 8)
    fail(ErrorKind::Usage, "network config: " + std::to_string(c.widths.size()) +
                               " widths (the UNet's depth) is outside [2, 8]");
  for (size_t i = 0; i < c.widths.size(); ++i)
    if (c.widths[i] < 1 || c.widths[i] > 4096)
      fail(ErrorKind::Usage, "network config: width s" + std::to_string(i + 1) + " = " +
                                 std::to_string(c.widths[i]) + " is outside [1, 4096]");
  if (c.head_width < 1 || c.head_width > 4096)
    fail(ErrorKind::Usage,
         "network config: head_width = " + std::to_string(c.head_width) + " is outside [1, 4096]");
  if (!std::isfinite(c.r) || c.r <= 0)
    fail(ErrorKind::Usage,
         "network config: line neighbourhood r = " + std::to_string(c.r) + " must be finite and > 0");
}

NetConfig detect_config(const std::vector<Tensor>& tensors) {
  NetConfig c;
  c.widths.clear();
  auto find = [&](const std::string& name) -> const Tensor* {
    for (const auto& x : tensors)
      if (x.name == name) return &x;
    return nullptr;
  };
  // block1..block4 are required (DeepLSD's depth); deeper blocks are read while they exist.
  for (int i = 0; i < 8; ++i) {
    const std::string name = "backbone.block" + std::to_string(i + 1) + ".0.weight";
    const Tensor* t = find(name);
    if (!t && i >= 4) break;
    if (!t) fail(ErrorKind::Input, "cannot detect the network widths: tensor '" + name + "' is absent");
    if (t->shape.size() != 4 || t->shape[0] < 1 || t->shape[0] > 4096)
      fail(ErrorKind::Input, "cannot detect the network widths: tensor '" + name +
                                 "' has an unexpected shape (want [cout, cin, 3, 3])");
    c.widths.push_back(static_cast<int>(t->shape[0]));
  }
  if (const Tensor* t = find("df_head.0.weight"); t && t->shape.size() == 4 && t->shape[0] >= 1)
    c.head_width = static_cast<int>(t->shape[0]);
  c.r = 5.0f;
  return c;
}

namespace {

std::string shape_str(const std::vector<int64_t>& s) {
  std::ostringstream o;
  o << '[';
  for (size_t i = 0; i < s.size(); ++i) o << (i ? "," : "") << s[i];
  o << ']';
  return o.str();
}

}  // namespace

void validate_weights(const Weights& w, const std::string& source) {
  try {
    validate_config(w.config);
  } catch (const Error& e) {
    fail(ErrorKind::Input, source + ": " + e.what());
  }
  const auto want = expected_tensors(w.config);
  if (w.tensors.size() != want.size())
    fail(ErrorKind::Input, source + ": " + std::to_string(w.tensors.size()) + " tensors, expected " +
                               std::to_string(want.size()) + " for widths " +
                               shape_str({w.config.widths.begin(), w.config.widths.end()}));
  for (size_t i = 0; i < want.size(); ++i) {
    const Tensor& t = w.tensors[i];
    if (t.name != want[i].name)
      fail(ErrorKind::Input, source + ": tensor #" + std::to_string(i) + " is '" + t.name + "', expected '" +
                                 want[i].name + "'");
    if (t.shape != want[i].shape)
      fail(ErrorKind::Input, source + ": tensor '" + t.name + "' has shape " + shape_str(t.shape) +
                                 ", expected " + shape_str(want[i].shape));
    if (static_cast<int64_t>(t.data.size()) != t.numel())
      fail(ErrorKind::Internal, source + ": tensor '" + t.name + "' holds " + std::to_string(t.data.size()) +
                                    " values for shape " + shape_str(t.shape));
    const bool var = t.name.ends_with(".running_var");
    for (size_t k = 0; k < t.data.size(); ++k) {
      if (!std::isfinite(t.data[k]))
        fail(ErrorKind::Input, source + ": tensor '" + t.name + "' element " + std::to_string(k) + " is " +
                                   (std::isnan(t.data[k]) ? "NaN" : "infinite"));
      if (var && t.data[k] < 0)
        fail(ErrorKind::Input, source + ": tensor '" + t.name + "' element " + std::to_string(k) +
                                   " is negative (" + std::to_string(t.data[k]) + ")");
    }
  }
}

Weights make_weights(const NetConfig& config, std::vector<Tensor> tensors, const std::string& source) {
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < tensors.size(); ++i)
    if (!index.emplace(tensors[i].name, i).second)
      fail(ErrorKind::Input, source + ": tensor '" + tensors[i].name + "' appears twice");
  Weights w;
  w.config = config;
  for (const auto& spec : expected_tensors(config)) {
    auto it = index.find(spec.name);
    if (it == index.end()) fail(ErrorKind::Input, source + ": tensor '" + spec.name + "' is absent");
    w.tensors.push_back(std::move(tensors[it->second]));
    index.erase(it);
  }
  if (!index.empty())
    fail(ErrorKind::Input, source + ": unexpected tensor '" + index.begin()->first + "' (" +
                               std::to_string(index.size()) + " unexpected in all)");
  validate_weights(w, source);
  return w;
}

namespace {

// splitmix64 (Steele, Lea, Flood 2014): output k of the stream seeded with `seed`.
uint64_t splitmix64(uint64_t seed, uint64_t k) {
  uint64_t z = seed + k * 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct Range {
  double lo, hi;
};

bool is_conv(const std::string& name) {
  for (const char* p : {".0.", ".3.", ".6."})
    if (name.find(p) != std::string::npos) return true;
  return false;
}

// Value range of one tensor (see InitKind); fan_in is that of the conv the tensor belongs to.
Range init_range(const std::string& name, double fan_in, InitKind kind) {
  const bool pt = kind == InitKind::PyTorch;
  if (!pt && name.ends_with(".6.bias")) return {0.5, 1.5};  // keeps df_norm > 0: DF not saturated at r
  if (is_conv(name)) {
    const bool weight = name.ends_with(".weight");
    const double b = pt ? 1.0 / std::sqrt(fan_in) : (weight ? std::sqrt(6.0 / fan_in) : 0.1);
    return {-b, b};
  }
  if (name.ends_with(".weight")) return pt ? Range{1, 1} : Range{0.5, 1.5};
  if (name.ends_with(".bias")) return pt ? Range{0, 0} : Range{-0.5, 0.5};
  if (name.ends_with(".running_mean")) return pt ? Range{0, 0} : Range{0, 0.5};
  return pt ? Range{1, 1} : Range{0.5, 2.0};  // running_var
}

}  // namespace

Weights random_weights(const NetConfig& config, uint64_t seed, InitKind kind) {
  validate_config(config);
  Weights w;
  w.config = config;
  uint64_t k = 0;
  double fan_in = 1;
  for (const auto& spec : expected_tensors(config)) {
    if (spec.shape.size() == 4) fan_in = double(spec.shape[1] * spec.shape[2] * spec.shape[3]);
    const Range r = init_range(spec.name, fan_in, kind);
    Tensor t{spec.name, spec.shape, std::vector<float>(size_t(spec.numel()))};
    for (auto& v : t.data) {
      const double u = double(splitmix64(seed, ++k) >> 40) * 0x1p-24;
      v = static_cast<float>(r.lo + (r.hi - r.lo) * u);
    }
    w.tensors.push_back(std::move(t));
  }
  return w;
}

}  // namespace dlsd::net
