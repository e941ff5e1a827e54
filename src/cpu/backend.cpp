#include "dlsd/cpu/backend.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "dlsd/error.hpp"
#include "network.hpp"

namespace dlsd::cpu {

namespace {

class CpuBackend final : public net::Backend {
 public:
  CpuBackend(const net::Weights& w, const CpuOptions& opt) : w_(w), net_(w_, opt) {
    if (!(w_.config.r > 0) || !std::isfinite(w_.config.r))
      fail(ErrorKind::Input, "cpu backend: NetConfig.r must be > 0, got " + std::to_string(w_.config.r));
  }
  std::string name() const override { return "cpu"; }
  const net::NetConfig& config() const override { return w_.config; }

  net::Fields forward_tile(ImageView<const float> img, const net::TileGeometry& where) override {
    if (img.empty()) fail(ErrorKind::Usage, "cpu backend: forward() got an empty image");
    const auto t0 = std::chrono::steady_clock::now();
    const std::size_t n = std::size_t(img.width) * std::size_t(img.height);
    net::Fields f{Image<float>(img.width, img.height), Image<float>(img.width, img.height)};
    // The input is read in place when it is contiguous; the heads write DF/AF's buffers, which
    // are then transformed in place: DF = r exp(-df_norm) (facts 1.4).
    const float* x = img.data;
    if (img.stride != img.width) {
      in_.resize(n);
      for (int y = 0; y < img.height; ++y)
        std::copy_n(img.row(y), img.width, in_.data() + std::size_t(y) * img.width);
      x = in_.data();
    }
    net_.infer(x, img.height, img.width, where, f.df.data(), f.af.data());
    const float r = w_.config.r;
    for (std::size_t i = 0; i < n; ++i) f.df.data()[i] = r * std::exp(-f.df.data()[i]);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    timings_ = net_.timings();
    timings_.push_back({"total", ms});
    return f;
  }
  // Arena + workspaces + the two output fields (+ a copy of a strided input).
  uint64_t memory_need(int w, int h) const override {
    return net_.infer_bytes(h, w) + uint64_t(w) * uint64_t(h) * 3 * sizeof(float);
  }
  uint64_t default_memory_budget() const override { return default_cpu_budget(); }
  void release_memory() override {
    net_.release();
    std::vector<float>().swap(in_);
  }
  std::vector<net::LayerTime> last_timings() const override { return timings_; }

 private:
  net::Weights w_;
  UNet net_;
  std::vector<float> in_;
  std::vector<net::LayerTime> timings_;
};

}  // namespace

uint64_t default_cpu_budget() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  const uint64_t phys = pages > 0 && page > 0 ? uint64_t(pages) * uint64_t(page) : uint64_t(4) << 30;
  return std::clamp(phys / kBudgetShare, kBudgetMin, kBudgetMax);
}

std::unique_ptr<net::Backend> make_cpu_backend(const net::Weights& weights, const CpuOptions& options) {
  if (options.threads < 0)
    fail(ErrorKind::Usage, "cpu backend: threads must be >= 0, got " + std::to_string(options.threads));
  return std::make_unique<CpuBackend>(weights, options);
}

}  // namespace dlsd::cpu
