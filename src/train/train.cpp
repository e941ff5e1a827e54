#include "dlsd/train/train.hpp"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>

#include "checkpoint.hpp"
#include "data.hpp"
#include "dlsd/error.hpp"
#include "dlsd/log.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"
#include "plot.hpp"

namespace fs = std::filesystem;

namespace dlsd::train {
namespace {

std::atomic<bool> g_stop{false};  // set by SIGINT/SIGTERM: checkpoint, then stop
extern "C" void on_signal(int) {
  g_stop = true;
}

using Clock = std::chrono::steady_clock;

double mean_val_loss(cpu::Trainer& t, const std::vector<Batch>& val) {
  double sum = 0;
  int n = 0;
  for (const auto& b : val) {
    sum += t.evaluate(b.view()).total * b.n;
    n += b.n;
  }
  return n ? sum / n : 0;
}

std::vector<CurvePoint> read_log(const std::string& csv) {
  std::vector<CurvePoint> pts;
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    double step, time, lr, train, val;
    if (ss >> step >> time >> lr >> train >> val) pts.push_back({step, train, val});
  }
  return pts;
}

// On --resume: drop the log rows after the checkpoint's step. A run killed between a checkpoint
// and the next one has logged validations that the resumed run will log again.
void truncate_log(const std::string& csv, long step) {
  std::ifstream f(csv);
  if (!f) return;
  std::string header, line, kept;
  std::getline(f, header);
  while (std::getline(f, line)) {
    std::istringstream ss(line);
    long row_step = 0;
    if (ss >> row_step && row_step <= step) kept += line + "\n";
  }
  f.close();
  std::ofstream(csv) << header << "\n" << kept;
}

std::string rng_state(const std::mt19937_64& r) {
  std::ostringstream s;
  s << r;
  return s.str();
}

// OUT without its .dlsd extension: its snapshots are STEM.stepDIGITS.dlsd (snapshot_path).
std::string snapshot_stem(const std::string& out) {
  return fs::path(out).extension() == ".dlsd" ? out.substr(0, out.size() - 5) : out;
}

// Whether a snapshot of an earlier run of OUT lies beside it.
bool has_snapshots(const std::string& out) {
  const fs::path stem(snapshot_stem(out));
  const std::string prefix = stem.filename().string() + ".step";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(stem.has_parent_path() ? stem.parent_path() : ".", ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() <= prefix.size() + 5 || !n.starts_with(prefix) || !n.ends_with(".dlsd")) continue;
    const std::string digits = n.substr(prefix.size(), n.size() - prefix.size() - 5);
    if (std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c); }))
      return true;
  }
  return false;
}

}  // namespace

void TrainConfig::validate() const {
  net::validate_config(net);
  if (out.empty()) fail(ErrorKind::Usage, "train: -o OUT is required");
  if (batch < 1 || batch > 256) fail(ErrorKind::Usage, "batch must be in [1, 256]");
  if (aug.crop < 32 || aug.crop > 2048) fail(ErrorKind::Usage, "crop must be in [32, 2048]");
  if (!(lr > 0 && lr < 1)) fail(ErrorKind::Usage, "lr must be in (0, 1)");
  if (!(synthetic >= 0 && synthetic <= 1)) fail(ErrorKind::Usage, "synthetic must be a fraction in [0, 1]");
  if (max_steps < 1 || val_every < 1 || patience < 0 || log_every < 1)
    fail(ErrorKind::Usage, "bad step counts");
  if (!(checkpoint_minutes > 0) || !(max_hours >= 0)) fail(ErrorKind::Usage, "bad time limits");
  if (snapshot_every < 0) fail(ErrorKind::Usage, "snapshot_every must be >= 0 steps (0 = none)");
}

std::string snapshot_path(const std::string& out, int64_t step) {
  char num[32];
  std::snprintf(num, sizeof num, ".step%06lld.dlsd", static_cast<long long>(step));
  return snapshot_stem(out) + num;
}

Eta training_eta(int64_t steps_left, double steps_per_s, double max_hours, double elapsed_s) {
  const double by_steps = double(std::max<int64_t>(steps_left, 0)) / std::max(steps_per_s, 1e-12);
  if (max_hours > 0 && max_hours * 3600 - elapsed_s < by_steps)
    return {std::max(0.0, max_hours * 3600 - elapsed_s), true};
  return {by_steps, false};
}

int64_t run_training(const TrainConfig& cfg) {
  cfg.validate();
  const std::string ckpt = cfg.out + ".ckpt", csv = cfg.out + ".log.csv", png = cfg.out + ".curves.png";
  if (!cfg.resume && !cfg.overwrite && (fs::exists(cfg.out) || fs::exists(ckpt) || has_snapshots(cfg.out)))
    fail(ErrorKind::Usage,
         "'" + cfg.out +
             "', its checkpoint or a snapshot of it exists: resume must be set to continue it, "
             "or overwrite must be set to start over");
  std::vector<Pair> pairs = list_pairs(cfg.images, cfg.gt), val_pairs;
  if (!cfg.exclude.empty()) {
    const std::size_t n = exclude_pairs(pairs, cfg.images, read_image_list(cfg.exclude), cfg.exclude);
    log_parts(LogLevel::Info, "train: ", n, " images of ", cfg.exclude, " excluded");
    if (pairs.empty()) fail(ErrorKind::Input, "no training image is left after excluding " + cfg.exclude);
  }
  if (!cfg.val_images.empty()) {
    val_pairs = list_pairs(cfg.val_images, cfg.val_gt.empty() ? cfg.gt : cfg.val_gt);
  } else if (pairs.size() >= 2) {  // hold out every 20th image (at least one)
    const std::size_t every = std::min<std::size_t>(20, pairs.size());
    std::vector<Pair> tr;
    for (std::size_t i = 0; i < pairs.size(); ++i)
      (i % every == every - 1 ? val_pairs : tr).push_back(pairs[i]);
    pairs.swap(tr);
  } else {
    val_pairs = pairs;  // a single image: validate on it
  }
  if (int(val_pairs.size()) > cfg.val_max) val_pairs.resize(std::size_t(cfg.val_max));
  const std::vector<Batch> val = validation_batches(val_pairs, cfg.aug.crop, cfg.batch);
  if (cfg.synthetic > 0) log_parts(LogLevel::Info, "train: ", cfg.synthetic * 100, " % of the examples synthetic");
  log_parts(LogLevel::Info, "train: ", pairs.size(), " training images, ", val_pairs.size(),
            " validation, width ", (cfg.net.is_tiny() ? "tiny" : "full"), ", crop ", cfg.aug.crop, ", batch ",
            cfg.batch);

  const net::Weights init =
      cfg.init.empty() ? net::random_weights(cfg.net, cfg.seed) : net::load_weights(cfg.init);
  cpu::AdamOptions adam;
  adam.lr = cfg.lr;
  cpu::CpuOptions engine;
  engine.threads = cfg.threads;
  cpu::Trainer trainer(init, adam, engine);
  LoopState st;
  st.lr = cfg.lr;
  std::mt19937_64 rng(cfg.seed);
  if (cfg.resume) {
    st = load_checkpoint(ckpt, trainer);
    std::istringstream(st.rng) >> rng;
    if (cfg.lr_override && cfg.lr != st.lr) {
      log_parts(LogLevel::Info, "train: learning rate ", st.lr,
                " of the checkpoint replaced by the configured ", cfg.lr);
      st.lr = cfg.lr;
      st.bad_validations = 0;
      trainer.set_learning_rate(st.lr);
    }
    truncate_log(csv, long(st.step));
    log_parts(LogLevel::Info, "train: resumed at step ", st.step, ", lr ", st.lr, ", best val ", st.best_val);
  } else {
    std::ofstream(csv) << "step,elapsed_s,lr,train_loss,val_loss,train_df,train_angle\n";
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  const auto t_start = Clock::now();
  const double elapsed0 = st.elapsed_s;
  auto elapsed = [&] { return elapsed0 + std::chrono::duration<double>(Clock::now() - t_start).count(); };
  auto last_ckpt = Clock::now();
  // Prefetch: the next batch is prepared on another thread during the current step. The
  // checkpoint stores the generator state from before the pending batch's seed was drawn, so a
  // resumed run draws exactly the batches an uninterrupted one would.
  std::string rng_before_pending;
  auto prefetch = [&] {
    rng_before_pending = rng_state(rng);
    return std::async(std::launch::async, [&, seed = rng()] {
      std::mt19937_64 r(seed);
      return random_batch(pairs, cfg.batch, cfg.aug, r, cfg.synthetic);
    });
  };
  auto next = prefetch();
  double run_loss = 0, run_df = 0, run_ang = 0;
  int run_n = 0;
  const int64_t first_step = st.step;
  while (st.step < cfg.max_steps && !g_stop) {
    Batch b = next.get();
    next = prefetch();
    const cpu::LossValues lv = trainer.train_step(b.view());
    if (!std::isfinite(lv.total))
      fail(ErrorKind::Internal, "training diverged (loss is not finite) at step " + std::to_string(st.step));
    ++st.step;
    run_loss += lv.total, run_df += lv.df, run_ang += lv.angle, ++run_n;
    if (st.step % cfg.log_every == 0) {
      const double rate = double(st.step - first_step) / std::max(1e-9, elapsed() - elapsed0);
      const Eta eta = training_eta(cfg.max_steps - st.step, rate, cfg.max_hours, elapsed());
      log_parts(LogLevel::Info, "step ", st.step, "  loss ", run_loss / run_n, " (df ", run_df / run_n,
                ", angle ", run_ang / run_n, ")  lr ", st.lr, "  ", 1.0 / rate, " s/step  ETA ",
                eta.seconds / 3600, eta.by_hours ? " h (--hours)" : " h");
    }
    const bool hours_up = cfg.max_hours > 0 && elapsed() > cfg.max_hours * 3600;
    if (st.step % cfg.val_every == 0 || st.step == cfg.max_steps || hours_up) {
      const double v = mean_val_loss(trainer, val);
      // ReduceLROnPlateau(mode min, threshold 1e-4 rel, patience, factor 0.1), facts 6.3.
      if (v < st.best_val * (1 - 1e-4)) {
        st.best_val = v;
        st.bad_validations = 0;
        net::save_weights(cfg.out, trainer.weights(),
                          cfg.fp16 ? net::WeightDtype::F16 : net::WeightDtype::F32, true);
      } else if (++st.bad_validations > cfg.patience) {
        st.lr *= 0.1;
        st.bad_validations = 0;
        trainer.set_learning_rate(st.lr);
        log_parts(LogLevel::Info, "train: validation plateau, lr -> ", st.lr);
      }
      std::ofstream(csv, std::ios::app)
          << st.step << ',' << elapsed() << ',' << st.lr << ',' << run_loss / std::max(1, run_n) << ',' << v
          << ',' << run_df / std::max(1, run_n) << ',' << run_ang / std::max(1, run_n) << "\n";
      log_parts(LogLevel::Info, "validation at step ", st.step, ": ", v, " (best ", st.best_val, ")");
      plot_curves(png, read_log(csv));
      run_loss = run_df = run_ang = 0;
      run_n = 0;
    }
    if (cfg.snapshot_every > 0 && st.step % cfg.snapshot_every == 0) {
      const std::string snap = snapshot_path(cfg.out, st.step);
      net::save_weights(snap, trainer.weights(), cfg.fp16 ? net::WeightDtype::F16 : net::WeightDtype::F32,
                        true);
      log_parts(LogLevel::Info, "train: snapshot of step ", st.step, " in ", snap);
    }
    if (Clock::now() - last_ckpt > std::chrono::duration<double>(cfg.checkpoint_minutes * 60) || hours_up ||
        st.lr < cfg.min_lr) {
      st.elapsed_s = elapsed();
      st.rng = rng_before_pending;
      save_checkpoint(ckpt, trainer, st);
      last_ckpt = Clock::now();
    }
    if (hours_up || st.lr < cfg.min_lr) break;
  }
  next.wait();
  st.elapsed_s = elapsed();
  st.rng = rng_before_pending;
  save_checkpoint(ckpt, trainer, st);
  log_parts(LogLevel::Info, "train: stopped at step ", st.step, (g_stop ? " (signal)" : ""),
            ", best validation loss ", st.best_val, "; checkpoint ", ckpt);
  return st.step;
}

}  // namespace dlsd::train
