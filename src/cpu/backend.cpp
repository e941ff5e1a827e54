#include "dlsd/cpu/backend.hpp"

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

  net::Fields forward(ImageView<const float> img) override {
    if (img.empty()) fail(ErrorKind::Usage, "cpu backend: forward() got an empty image");
    const auto t0 = std::chrono::steady_clock::now();
    in_.resize(std::size_t(img.width) * img.height);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) in_[std::size_t(y) * img.width + x] = img(x, y);
    net_.forward(in_.data(), 1, img.height, img.width, false, df_norm_, line_level_);
    net::Fields f{Image<float>(img.width, img.height), Image<float>(img.width, img.height)};
    const float r = w_.config.r;
    for (std::size_t i = 0; i < df_norm_.size(); ++i) {
      f.df.data()[i] = r * std::exp(-df_norm_[i]);
      f.af.data()[i] = line_level_[i];
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    timings_ = net_.timings();
    timings_.push_back({"total", ms});
    return f;
  }
  std::vector<net::LayerTime> last_timings() const override { return timings_; }

 private:
  net::Weights w_;
  UNet net_;
  std::vector<float> in_, df_norm_, line_level_;
  std::vector<net::LayerTime> timings_;
};

}  // namespace

std::unique_ptr<net::Backend> make_cpu_backend(const net::Weights& weights, const CpuOptions& options) {
  if (options.threads < 0)
    fail(ErrorKind::Usage, "cpu backend: threads must be >= 0, got " + std::to_string(options.threads));
  return std::make_unique<CpuBackend>(weights, options);
}

}  // namespace dlsd::cpu
