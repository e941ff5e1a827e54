// Whole-network checks of the CPU engine against PyTorch (tests/fixtures/cpu/train_step.bin,
// made by tools/make_cpu_fixtures.py): eval-mode forward (DF, AF), one train-mode step (outputs,
// loss of facts 6.4, every parameter gradient), and the weights and running statistics after
// one Adam step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "dlsd/cpu/backend.hpp"
#include "dlsd/cpu/trainer.hpp"
#include "dlsd/error.hpp"
#include "fixture_file.hpp"
#include "support/test_paths.hpp"

namespace dlsd::cpu {
namespace {

ErrorKind thrown_kind(const std::function<void()>& f) {
  try {
    f();
  } catch (const dlsd::Error& e) {
    return e.kind();
  }
  return ErrorKind::Internal;  // none thrown: a mismatch below
}

struct Fixture {
  std::map<std::string, test::FixtureTensor> fx;
  std::vector<std::string> order;
  net::Weights w0;
  int n = 0, h = 0, w = 0;
  Fixture() {
    const std::string path = dlsd::test::fixture("cpu/train_step.bin");
    fx = test::read_fixture(path);
    order = test::fixture_order(path);
    w0 = test::weights_with_prefix(fx, order, "w0/");
    const auto& s = fx.at("in/images").shape;
    n = int(s[0]);
    h = int(s[2]);
    w = int(s[3]);
  }
  TrainBatch batch() const {
    return {n,
            h,
            w,
            fx.at("in/images").data.data(),
            fx.at("in/gt_df").data.data(),
            fx.at("in/gt_af").data.data(),
            fx.at("in/valid").data.data()};
  }
};

double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    m = std::max(m, double(std::abs(a[i] - b[i])));
  return m;
}

// Engine variants: 0 default (2 threads), 1 Winograd on every 3x3 conv, 2 im2col + sgemm,
// 3 one thread, direct kernels only.
CpuOptions variant(int v) {
  CpuOptions o;
  o.threads = v == 3 ? 1 : 2;
  if (v == 1) o.winograd_min_pixels = 1;
  if (v == 2) o.force_gemm = true;
  if (v == 3) o.winograd_min_pixels = 0;
  return o;
}

class CpuNetVariant : public ::testing::TestWithParam<int> {};

double max_abs(const std::vector<float>& a) {
  double m = 0;
  for (float v : a) m = std::max(m, double(std::abs(v)));
  return m;
}

TEST_P(CpuNetVariant, EvalForwardMatchesPyTorch) {
  const Fixture F;
  auto be = make_cpu_backend(F.w0, variant(GetParam()));
  EXPECT_EQ(be->name(), "cpu");
  const std::size_t hw = std::size_t(F.h) * F.w;
  for (int i = 0; i < F.n; ++i) {
    ImageView<const float> img(F.fx.at("in/images").data.data() + i * hw, F.w, F.h);
    const net::Fields f = be->forward(img);
    const std::vector<float> df_ref(F.fx.at("eval/df").data.begin() + std::ptrdiff_t(i * hw),
                                    F.fx.at("eval/df").data.begin() + std::ptrdiff_t((i + 1) * hw));
    const std::vector<float> af_ref(F.fx.at("eval/af").data.begin() + std::ptrdiff_t(i * hw),
                                    F.fx.at("eval/af").data.begin() + std::ptrdiff_t((i + 1) * hw));
    EXPECT_LT(max_abs_diff(f.df.vec(), df_ref), 1e-3) << "image " << i;  // DF 1e-3 px
    EXPECT_LT(max_abs_diff(f.af.vec(), af_ref), 1e-4) << "image " << i;  // AF 1e-4 rad
  }
  const auto t = be->last_timings();
  ASSERT_EQ(t.size(), 11u);  // 10 blocks + total
  EXPECT_EQ(t.front().name, "block1");
  EXPECT_EQ(t[9].name, "angle_head");
  EXPECT_EQ(t.back().name, "total");
}

TEST_P(CpuNetVariant, TrainStepMatchesPyTorch) {
  const Fixture F;
  Trainer tr(F.w0, {}, variant(GetParam()));
  const LossValues l = tr.forward_backward(F.batch());
  const auto& ref_loss = F.fx.at("train/loss").data;
  EXPECT_NEAR(l.total, ref_loss[0], 1e-5 * std::abs(ref_loss[0]));
  EXPECT_NEAR(l.df, ref_loss[1], 1e-5 * std::abs(ref_loss[1]));
  EXPECT_NEAR(l.angle, ref_loss[2], 1e-5 * std::abs(ref_loss[2]));
  EXPECT_LT(max_abs_diff(tr.last_df_norm(), F.fx.at("train/df_norm").data), 1e-4);
  EXPECT_LT(max_abs_diff(tr.last_line_level(), F.fx.at("train/line_level").data), 1e-4);
  const auto& ws = tr.weights().tensors;
  int checked = 0;
  double worst = 0;
  for (std::size_t i = 0; i < ws.size(); ++i) {
    if (!tr.trainable(i)) continue;
    const auto& ref = F.fx.at("grad/" + ws[i].name).data;
    // Relative to the largest gradient of the tensor: float summation order differs.
    const double scale = std::max(max_abs(ref), 1e-6);
    worst = std::max(worst, max_abs_diff(tr.gradients()[i], ref) / scale);
    EXPECT_LT(max_abs_diff(tr.gradients()[i], ref) / scale, GetParam() == 1 ? 3e-4 : 1e-4)
        << ws[i].name << " (max |g| " << scale << ")";
    ++checked;
  }
  std::printf("worst relative gradient error %.3g\n", worst);
  int n_grad = 0;
  for (const auto& name : F.order) n_grad += name.rfind("grad/", 0) == 0;
  EXPECT_EQ(checked, n_grad);
  tr.adam_step();
  for (std::size_t i = 0; i < ws.size(); ++i) {
    const auto& ref = F.fx.at("w1/" + ws[i].name).data;
    // Adam's first step moves each weight by lr * g / (|g| + eps), about lr * sign(g): 2e-5 is 2%
    // of that. With Winograd everywhere (variant 1; in use only on large images) the gradient
    // rounding (~4e-5 of the tensor's largest) can flip the sign of near-zero entries, so there
    // only entries with |g| > 1e-3 max |g| are compared.
    const auto g = F.fx.find("grad/" + ws[i].name);
    const double gmax = g == F.fx.end() ? 0.0 : max_abs(g->second.data);
    double err = 0;
    for (std::size_t j = 0; j < ref.size(); ++j) {
      if (GetParam() == 1 && g != F.fx.end() && std::abs(g->second.data[j]) < 1e-3 * gmax) continue;
      err = std::max(err, double(std::abs(ws[i].data[j] - ref[j])));
    }
    EXPECT_LT(err, 2e-5) << ws[i].name;
  }
}

INSTANTIATE_TEST_SUITE_P(CpuNet, CpuNetVariant, ::testing::Values(0, 1, 2, 3));

TEST(CpuNet, EvaluateUsesRunningStatisticsAndLeavesThemAlone) {
  const Fixture F;
  Trainer tr(F.w0);
  const auto before = tr.weights().tensors;
  tr.evaluate(F.batch());
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(before[i].data, tr.weights().tensors[i].data);
  const std::size_t hw = std::size_t(F.h) * F.w;
  const auto& df_ref = F.fx.at("eval/df").data;
  double m = 0;
  for (std::size_t i = 0; i < F.n * hw; ++i)
    m = std::max(m, std::abs(5.0 * std::exp(-double(tr.last_df_norm()[i])) - df_ref[i]));
  EXPECT_LT(m, 1e-3);
}

// Buffers are shared between train and eval forwards: alternating them changes nothing (train
// mode ignores the running statistics, so a second identical step gives identical gradients).
TEST(CpuNet, TrainEvalTrainIsRepeatable) {
  const Fixture F;
  Trainer tr(F.w0);
  tr.forward_backward(F.batch());
  const auto g1 = tr.gradients();
  const auto loss_eval_1 = tr.evaluate(F.batch()).total;
  tr.forward_backward(F.batch());
  EXPECT_EQ(g1, tr.gradients());
  const auto loss_eval_2 = tr.evaluate(F.batch()).total;
  EXPECT_NE(loss_eval_1, loss_eval_2);  // the running statistics moved (momentum 0.1)
}

// Eval mode keeps the convolutions' rearranged weights across calls (Workspace::prepared): an
// Adam step or set_weights must drop them, so evaluating after either equals a fresh trainer
// built from the new weights, bit for bit.
TEST(CpuNet, EvaluateAfterWeightChangesUsesTheNewWeights) {
  const Fixture F;
  Trainer tr(F.w0);
  tr.evaluate(F.batch());  // fills the kept weights
  tr.train_step(F.batch());
  tr.evaluate(F.batch());
  const auto after_step = tr.last_line_level();
  Trainer fresh(tr.weights());
  fresh.evaluate(F.batch());
  EXPECT_EQ(after_step, fresh.last_line_level());
  Trainer at_start(F.w0);
  at_start.evaluate(F.batch());
  EXPECT_NE(after_step, at_start.last_line_level());  // the step changed the output

  net::Weights other = F.w0;
  for (auto& t : other.tensors)
    if (t.shape.size() == 4)
      for (float& v : t.data) v *= 0.5f;
  tr.set_weights(other);
  tr.evaluate(F.batch());
  Trainer from_other(other);
  from_other.evaluate(F.batch());
  EXPECT_EQ(tr.last_line_level(), from_other.last_line_level());
}

// Training works end to end: 60 Adam steps on one batch lower the loss a lot (overfitting), and
// the learning rate setter is honoured (lr 0 leaves the parameters unchanged).
TEST(CpuNet, AdamStepsOverfitOneBatch) {
  const Fixture F;
  Trainer tr(F.w0);
  const double first = tr.train_step(F.batch()).total;
  double last = first;
  for (int i = 0; i < 60; ++i) last = tr.train_step(F.batch()).total;
  EXPECT_LT(last, 0.6 * first) << "first " << first << " last " << last;
  std::printf("overfit: loss %.4f -> %.4f after 61 steps\n", first, last);
  tr.set_learning_rate(0.0);
  const auto before = tr.weights().tensors[0].data;
  tr.train_step(F.batch());
  EXPECT_EQ(before, tr.weights().tensors[0].data);
  EXPECT_EQ(tr.adam_state().step, 62);
  EXPECT_EQ(thrown_kind([&] { tr.set_learning_rate(-1.0); }), ErrorKind::Usage);
}

TEST(CpuNet, RejectsBadInput) {
  const Fixture F;
  net::Weights bad = F.w0;
  bad.tensors[0].shape[1] = 2;
  EXPECT_EQ(thrown_kind([&] { make_cpu_backend(bad); }), ErrorKind::Input);
  net::Weights missing = F.w0;
  missing.tensors.pop_back();
  EXPECT_EQ(thrown_kind([&] { Trainer t{missing}; }), ErrorKind::Input);
  Trainer tr(F.w0);
  TrainBatch b = F.batch();
  b.h = 4;
  EXPECT_EQ(thrown_kind([&] { tr.forward_backward(b); }), ErrorKind::Usage);
  auto be = make_cpu_backend(F.w0);
  Image<float> small(20, 7, 0.5f);
  EXPECT_EQ(thrown_kind([&] { be->forward(small.view()); }), ErrorKind::Input);  // < 8 rows
}

}  // namespace
}  // namespace dlsd::cpu
