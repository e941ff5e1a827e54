#include "dlsd/net/architecture.hpp"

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
  const auto [s1, s2, s3, s4] = c.widths;
  using K = BlockKind;
  // Facts 1.2 (encoder and decoder tables) and 1.3 (heads, inner width 64).
  return {
      {"backbone.block1", K::Encoder, 1, s1, s1},         {"backbone.block2", K::Encoder, s1, s2, s2},
      {"backbone.block3", K::Encoder, s2, s3, s3},        {"backbone.block4", K::Encoder, s3, s4, s4},
      {"backbone.deblock4", K::Decoder, s4, s3, s3},      {"backbone.deblock3", K::Decoder, s3 + s3, s3, s2},
      {"backbone.deblock2", K::Decoder, s2 + s2, s2, s1}, {"backbone.deblock1", K::Decoder, s1 + s1, s1, s1},
      {"df_head", K::Head, s1, kHeadWidth, kHeadWidth},   {"angle_head", K::Head, s1, kHeadWidth, kHeadWidth},
  };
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
  for (int i = 0; i < 4; ++i)
    if (c.widths[i] < 1 || c.widths[i] > 4096)
      fail(ErrorKind::Usage, "network config: width s" + std::to_string(i + 1) + " = " +
                                 std::to_string(c.widths[i]) + " is outside [1, 4096]");
  if (!std::isfinite(c.r) || c.r <= 0)
    fail(ErrorKind::Usage,
         "network config: line neighbourhood r = " + std::to_string(c.r) + " must be finite and > 0");
}

NetConfig detect_config(const std::vector<Tensor>& tensors) {
  NetConfig c;
  const std::string names[4] = {"backbone.block1.0.weight", "backbone.block2.0.weight",
                                "backbone.block3.0.weight", "backbone.block4.0.weight"};
  for (int i = 0; i < 4; ++i) {
    const Tensor* t = nullptr;
    for (const auto& x : tensors)
      if (x.name == names[i]) t = &x;
    if (!t) fail(ErrorKind::Input, "cannot detect the network widths: tensor '" + names[i] + "' is absent");
    if (t->shape.size() != 4 || t->shape[0] < 1 || t->shape[0] > 4096)
      fail(ErrorKind::Input, "cannot detect the network widths: tensor '" + names[i] +
                                 "' has an unexpected shape (want [cout, cin, 3, 3])");
    c.widths[i] = static_cast<int>(t->shape[0]);
  }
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
