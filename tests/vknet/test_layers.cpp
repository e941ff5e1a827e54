// Every Vulkan layer against the naive CPU reference (dlsd/net/reference.hpp) over random
// shapes, odd sizes and channel counts that are not multiples of 4 or 8 included. The
// arena is NaN-filled first, so a border or padded channel a shader forgets shows up.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <tuple>

#include "../runtime/vk_test.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/vknet/layers.hpp"

namespace dlsd::test {
namespace {

using net::ref::NCHW;

NCHW random_nchw(int c, int h, int w, std::mt19937& rng) {
  NCHW x(1, c, h, w);
  std::uniform_real_distribution<float> u(-1, 1);
  for (auto& v : x.data) v = u(rng);
  return x;
}

net::Tensor random_tensor(std::vector<int64_t> shape, std::mt19937& rng, float lo = -1, float hi = 1) {
  net::Tensor t{"t", std::move(shape), {}};
  t.data.resize(static_cast<size_t>(t.numel()));
  std::uniform_real_distribution<float> u(lo, hi);
  for (auto& v : t.data) v = u(rng);
  return t;
}

// max |a - b| / (1 + |b|), NaN counts as infinite.
double max_rel(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = std::fabs(double(a[i]) - double(b[i])) / (1.0 + std::fabs(double(b[i])));
    if (!(d == d)) return INFINITY;
    m = std::max(m, d);
  }
  return m;
}

class LayerTest : public VkTest {
 protected:
  vknet::LayerRunner run{ctx};
  std::mt19937 rng{1234};
};

struct ConvCase {
  int cin, cout, h, w;
  bool bn;
};
std::ostream& operator<<(std::ostream& o, const ConvCase& c) {
  return o << "cin=" << c.cin << " cout=" << c.cout << " h=" << c.h << " w=" << c.w << " bn=" << c.bn;
}

// Random input, weights and BN parameters of a conv case (drawn in this order), and the
// reference output: conv, then ReLU and BN when c.bn (the network's order).
struct ConvProblem {
  NCHW x, want;
  net::Tensor wt, b, g, be, mu, var;
  vknet::BnParams bn() const { return {&g, &be, &mu, &var}; }
};
ConvProblem conv_problem(const ConvCase& c, std::mt19937& rng) {
  ConvProblem p;
  p.x = random_nchw(c.cin, c.h, c.w, rng);
  p.wt = random_tensor({c.cout, c.cin, 3, 3}, rng);
  p.b = random_tensor({c.cout}, rng);
  p.g = random_tensor({c.cout}, rng, 0.5f, 1.5f);
  p.be = random_tensor({c.cout}, rng);
  p.mu = random_tensor({c.cout}, rng);
  p.var = random_tensor({c.cout}, rng, 0.5f, 2.0f);
  p.want = net::ref::conv2d(p.x, p.wt, p.b);
  if (c.bn) {
    net::ref::relu_inplace(p.want);
    net::ref::batchnorm_inplace(p.want, p.g, p.be, p.mu, p.var);
  }
  return p;
}

// Every conv shader variant (src/vknet/ops.hpp ConvVariant; -1 = the network's choice).
class ConvTest : public LayerTest, public ::testing::WithParamInterface<std::tuple<ConvCase, int>> {};

TEST_P(ConvTest, MatchesReference) {
  const ConvCase c = std::get<0>(GetParam());
  const int variant = std::get<1>(GetParam());
  const std::string name = variant < 0 ? "auto" : vknet::LayerRunner::conv_variant_name(variant);
  if (name == "conv3x3_r3c4i1" && c.cin != 1) GTEST_SKIP() << name << " is for one input channel only";
  run.set_conv_variant(variant);
  const ConvProblem p = conv_problem(c, rng);
  const vknet::BnParams bn = p.bn();
  const NCHW got = run.conv3x3(p.x, p.wt, p.b, c.bn ? &bn : nullptr);
  EXPECT_LT(max_rel(got.data, p.want.data), 2e-5)
      << c << " variant=" << variant << " (" << vknet::LayerRunner::conv_variant_name(variant) << ")";
}

// Small shapes cover every variant: odd sizes (1..41, widths not multiples of 8, odd heights for
// the 2-row shader), channel counts that are not multiples of 4 or 8.
INSTANTIATE_TEST_SUITE_P(
    Shapes, ConvTest,
    ::testing::Combine(::testing::Values(ConvCase{1, 8, 9, 7, true}, ConvCase{1, 4, 1, 1, true},
                                         ConvCase{3, 5, 2, 3, false}, ConvCase{4, 4, 8, 8, true},
                                         ConvCase{5, 12, 13, 6, true}, ConvCase{16, 16, 3, 17, true},
                                         ConvCase{7, 9, 11, 33, false}, ConvCase{12, 20, 10, 10, true},
                                         ConvCase{32, 24, 5, 31, true}, ConvCase{64, 64, 6, 5, true},
                                         ConvCase{9, 13, 1, 16, true}, ConvCase{6, 3, 17, 8, true},
                                         ConvCase{20, 36, 16, 41, true}),
                       ::testing::Range(-1, vknet::LayerRunner::conv_variants())));
// Photo-sized planes (> 2^20 texels per tensor: the 2D grid of linear_index()), the network's choice.
INSTANTIATE_TEST_SUITE_P(PhotoShapes, ConvTest,
                         ::testing::Combine(::testing::Values(ConvCase{1, 32, 330, 440, true},
                                                              ConvCase{32, 32, 330, 440, true},
                                                              ConvCase{40, 32, 330, 440, true}),
                                            ::testing::Values(-1)));

// Outputs larger than a storage-buffer binding are written in several dispatches of whole
// output planes (each binding starts at its first plane): forced here with a small limit, for
// the network's choice and the tiled GPU variants (8-channel blocks: 2 planes per binding at least).
TEST_F(LayerTest, ConvSplitsOutputsLargerThanAStorageBinding) {
  for (const int variant : {-1, 6, 8})
    for (const ConvCase c : {ConvCase{20, 36, 16, 41, true}, ConvCase{7, 9, 11, 33, false},
                             ConvCase{1, 32, 13, 20, true}, ConvCase{12, 20, 10, 10, true}})
      for (int planes : {1, 2, 3}) {
        if (variant >= 0 && planes < 2) continue;
        run.set_conv_variant(variant);
        const ConvProblem p = conv_problem(c, rng);
        const vknet::BnParams bn = p.bn();
        // `planes` output planes per binding (+ alignment slack).
        run.set_storage_limit(static_cast<uint64_t>(planes) * (c.w + 2) * (c.h + 2) * 16 + 256);
        const NCHW got = run.conv3x3(p.x, p.wt, p.b, c.bn ? &bn : nullptr);
        EXPECT_LT(max_rel(got.data, p.want.data), 2e-5)
            << c << " planes per binding=" << planes << " variant " << variant;
      }
}

struct PoolCase {
  int c, h, w;
};
std::ostream& operator<<(std::ostream& o, const PoolCase& c) {
  return o << "c=" << c.c << " h=" << c.h << " w=" << c.w;
}
// Second parameter: outputs through storage buffers (true, the default path) or through storage
// texel buffers (false: the fallback for outputs beyond maxStorageBufferRange).
class PoolTest : public LayerTest, public ::testing::WithParamInterface<std::tuple<PoolCase, bool>> {};

TEST_P(PoolTest, MatchesReference) {
  const PoolCase c = std::get<0>(GetParam());
  if (!std::get<1>(GetParam())) run.set_storage_limit(0);
  const NCHW x = random_nchw(c.c, c.h, c.w, rng);
  const NCHW got = run.avgpool2(x), want = net::ref::avgpool2(x);
  ASSERT_EQ(got.h, want.h);
  ASSERT_EQ(got.w, want.w);
  EXPECT_LT(max_rel(got.data, want.data), 1e-6) << "c=" << c.c << " h=" << c.h << " w=" << c.w;
}

INSTANTIATE_TEST_SUITE_P(Shapes, PoolTest,
                         ::testing::Combine(::testing::Values(PoolCase{1, 2, 2}, PoolCase{3, 5, 7},
                                                              PoolCase{8, 9, 8}, PoolCase{6, 33, 3},
                                                              PoolCase{16, 10, 41}, PoolCase{32, 330, 440}),
                                            ::testing::Bool()));

struct UpCase {
  int cd, hd, wd, cs, hs, ws;
};
std::ostream& operator<<(std::ostream& o, const UpCase& c) {
  return o << "dec " << c.cd << "x" << c.hd << "x" << c.wd << " skip " << c.cs << "x" << c.hs << "x" << c.ws;
}
// Output path: 0 = storage texel buffer (fallback), 1 = one storage-buffer binding, 2 = bindings
// of 2 planes each (several dispatches).
class UpcatTest : public LayerTest, public ::testing::WithParamInterface<std::tuple<UpCase, int>> {};

TEST_P(UpcatTest, MatchesReference) {
  const UpCase c = std::get<0>(GetParam());
  if (std::get<1>(GetParam()) == 0) run.set_storage_limit(0);
  if (std::get<1>(GetParam()) == 2) run.set_storage_limit(2ull * (c.ws + 2) * (c.hs + 2) * 16 + 256);
  const NCHW dec = random_nchw(c.cd, c.hd, c.wd, rng), skip = random_nchw(c.cs, c.hs, c.ws, rng);
  const NCHW got = run.upsample_concat(dec, skip), want = net::ref::upsample_concat(dec, skip);
  ASSERT_EQ(got.data.size(), want.data.size());
  for (size_t i = 0; i < got.data.size(); ++i)
    if (!(std::fabs(got.data[i] - want.data[i]) <= 1e-5f * (1 + std::fabs(want.data[i])))) {
      ADD_FAILURE() << "first difference at flat index " << i << " (channel " << i / (size_t(c.hs) * c.ws)
                    << "): got " << got.data[i] << ", want " << want.data[i];
      break;
    }
  EXPECT_LT(max_rel(got.data, want.data), 1e-5)
      << "dec " << c.cd << "x" << c.hd << "x" << c.wd << " skip " << c.cs << "x" << c.hs << "x" << c.ws;
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, UpcatTest,
    ::testing::Combine(::testing::Values(UpCase{4, 4, 3, 4, 9, 7}, UpCase{3, 5, 4, 5, 10, 8},
                                         UpCase{8, 1, 1, 4, 2, 3}, UpCase{16, 20, 16, 8, 41, 33},
                                         UpCase{5, 2, 2, 7, 5, 5}, UpCase{8, 165, 220, 32, 330, 440},
                                         UpCase{64, 165, 220, 32, 330, 440}),
                       ::testing::Values(0, 1, 2)));

TEST_F(LayerTest, HeadsMatchReference) {
  for (int c : {64, 6}) {
    const NCHW df = random_nchw(c, 7, 9, rng), af = random_nchw(c, 7, 9, rng);
    const net::Tensor dw = random_tensor({1, c, 1, 1}, rng), db = random_tensor({1}, rng);
    const net::Tensor aw = random_tensor({1, c, 1, 1}, rng), ab = random_tensor({1}, rng);
    NCHW dn = net::ref::conv2d(df, dw, db);
    net::ref::relu_inplace(dn);
    const NCHW an = net::ref::conv2d(af, aw, ab);
    const auto want_df = net::ref::df_transform(dn, 5.0f), want_af = net::ref::af_transform(an);
    const auto [got_df, got_af] = run.heads(df, af, dw, db, aw, ab, 5.0f);
    EXPECT_LT(max_rel(got_df.vec(), want_df.vec()), 1e-5) << "c=" << c;
    EXPECT_LT(max_rel(got_af.vec(), want_af.vec()), 1e-5) << "c=" << c;
  }
}

}  // namespace
}  // namespace dlsd::test
