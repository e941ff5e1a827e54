// Trainer: augmentation keeps image and fields consistent; training lowers the loss on a
// synthetic dataset; an interrupted + resumed run equals an uninterrupted one bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "dlsd/error.hpp"
#include "dlsd/gt/gt_io.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/net/weights_io.hpp"
#include "dlsd/train/augment.hpp"
#include "dlsd/train/synthetic.hpp"
#include "dlsd/train/train.hpp"
#include "train/data.hpp"

namespace fs = std::filesystem;

namespace {

fs::path tmpdir(const std::string& name) {
  auto d = fs::temp_directory_path() / ("dlsd_train_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A synthetic photo: random bright bars on a dark background, and its exact GT fields.
void make_sample(const fs::path& img_dir, const fs::path& gt_dir, int idx, int w, int h) {
  std::mt19937_64 rng(idx);
  std::uniform_real_distribution<double> ux(4, w - 4), uy(4, h - 4);
  dlsd::Segments segs;
  dlsd::Image<std::uint8_t> img(w, h, 40);
  for (int k = 0; k < 4; ++k) {
    const dlsd::Segment s{ux(rng), uy(rng), ux(rng), uy(rng)};
    if (s.length() < 15) continue;
    segs.push_back(s);
  }
  const auto ras = dlsd::gt::rasterize(segs, w, h, {16.0, dlsd::gt::AngleMode::Segment});
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (ras.df(x, y) < 1.0f) img(x, y) = 210;  // a 2 px bar on each segment
  const std::string name = "img" + std::to_string(idx);
  dlsd::io::save_image((img_dir / (name + ".png")).string(), img.data(), w, h, 1);
  dlsd::gt::GtFields g;
  g.df = ras.df;
  g.af = ras.af;
  g.count = dlsd::Image<std::uint8_t>(w, h, 100);
  g.hits = dlsd::Image<std::uint8_t>(w, h, 0);
  dlsd::gt::save_gt((gt_dir / (name + ".gt.png")).string(), g);
}

dlsd::train::TrainConfig small_config(const fs::path& root) {
  const auto img = root / "images", gt = root / "gt";
  fs::create_directories(img);
  fs::create_directories(gt);
  for (int i = 0; i < 6; ++i) make_sample(img, gt, i, 72, 56);
  dlsd::train::TrainConfig c;
  c.images = img.string();
  c.gt = gt.string();
  c.out = (root / "model.dlsd").string();
  c.net = dlsd::net::NetConfig::tiny();
  c.batch = 2;
  c.aug.crop = 48;
  c.val_every = 5;
  c.log_every = 100;
  c.threads = 1;  // deterministic reductions
  c.fp16 = false;
  return c;
}

double mean_abs_diff(const dlsd::net::Weights& a, const dlsd::net::Weights& b) {
  double s = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.tensors.size(); ++i)
    for (std::size_t k = 0; k < a.tensors[i].data.size(); ++k, ++n)
      s += std::fabs(a.tensors[i].data[k] - b.tensors[i].data[k]);
  return s / double(n);
}

}  // namespace

TEST(Augment, ResizeScalesDistances) {
  // A vertical line at x = 20 in a 40 x 30 field; upscaling x2 must double the distances.
  const dlsd::Segments segs{{20, 0, 20, 29}};
  const auto ras = dlsd::gt::rasterize(segs, 40, 30, {16.0, dlsd::gt::AngleMode::Segment});
  dlsd::Image<std::uint8_t> img(40, 30, 0);
  dlsd::train::AugmentOptions o;
  o.crop = 60;  // short side 30 -> 60: scale 2
  o.max_upscale = 1.0;
  std::mt19937_64 rng(1);
  const auto ex = dlsd::train::resize_and_crop(img.view(), ras.df.view(), ras.af.view(), o, rng);
  ASSERT_EQ(ex.df.width(), 60);
  // The resized line sits near x = 2 * 20 + 0.5 within the crop's frame; check the max-min spread.
  float dmax = 0;
  for (int x = 0; x < ex.df.width(); ++x) dmax = std::max(dmax, ex.df(x, 30));
  EXPECT_GT(dmax, 16.0f * 0.99f);  // far pixels clip at max_dist
  // AF keeps the vertical direction pi/2 (nearest resampling).
  EXPECT_NEAR(ex.af(30, 30), float(M_PI / 2), 1e-5);
  // A pixel at source distance 3 px (x = 17) lands at about 6 px.
  bool found = false;
  for (int x = 0; x < ex.df.width(); ++x)
    if (std::fabs(ex.df(x, 30) - 6.0f) < 0.8f) found = true;
  EXPECT_TRUE(found);
}

TEST(Augment, PhotometricKeepsSizeAndRange) {
  // A ramp with a bright square: structure the primitives (brightness, contrast, noise, shade,
  // blur, darkening, JPEG) must keep, in a range they must not saturate.
  dlsd::Image<std::uint8_t> img(64, 48);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x)
      img(x, y) = std::uint8_t(x > 20 && x < 40 && y > 10 && y < 30 ? 220 : 40 + 2 * x);
  auto mean_of = [](const dlsd::Image<std::uint8_t>& a) {
    double m = 0;
    for (auto v : a.vec()) m += v;
    return m / double(a.size());
  };
  auto correlation = [&](const dlsd::Image<std::uint8_t>& a, const dlsd::Image<std::uint8_t>& b) {
    const double ma = mean_of(a), mb = mean_of(b);
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const double da = a.vec()[i] - ma, db = b.vec()[i] - mb;
      sab += da * db, saa += da * da, sbb += db * db;
    }
    return sab / std::sqrt(saa * sbb + 1e-12);
  };
  dlsd::train::AugmentOptions o;
  int changed = 0;
  double lowest_mean = 255, lowest_corr = 1;
  for (int seed = 0; seed < 20; ++seed) {
    std::mt19937_64 rng(seed), again(seed);
    auto copy = img, copy2 = img;
    dlsd::train::photometric_augment(copy, o, rng);
    dlsd::train::photometric_augment(copy2, o, again);
    ASSERT_EQ(copy.width(), 64);
    ASSERT_EQ(copy.height(), 48);
    EXPECT_EQ(copy.vec(), copy2.vec()) << "seed " << seed << ": not reproducible";
    changed += copy.vec() != img.vec();
    // Still the same picture, not saturated: mean in range, structure kept. (Darkening brings
    // the mean down to 5.8 at seed 17, noise and blur the correlation to 0.45 at seed 5.)
    const double m = mean_of(copy), c = correlation(copy, img);
    EXPECT_GT(m, 2.0) << "seed " << seed;
    EXPECT_LT(m, 253.0) << "seed " << seed;
    EXPECT_GT(c, 0.3) << "seed " << seed;
    lowest_mean = std::min(lowest_mean, m);
    lowest_corr = std::min(lowest_corr, c);
  }
  std::printf("photometric: lowest mean %.1f, lowest correlation with the input %.3f\n", lowest_mean,
              lowest_corr);
  // n_used = randint(0, 7): about 1 seed in 7 leaves the image alone.
  EXPECT_GE(changed, 12);
  // No primitive allowed: the image is unchanged.
  o.max_primitives = 0;
  std::mt19937_64 rng(3);
  auto copy = img;
  dlsd::train::photometric_augment(copy, o, rng);
  EXPECT_EQ(copy.vec(), img.vec());
}

// The progress line's ETA: the steps left at the current rate, or the time left of --hours when
// the run will stop there first (the default 200000 steps at 24 s/step is 1333 h; --hours 0.4).
TEST(Train, EtaFollowsTheEarlierOfStepsAndHours) {
  using dlsd::train::training_eta;
  const auto steps = training_eta(199996, 1 / 24.0, 0, 100);
  EXPECT_NEAR(steps.seconds, 199996 * 24.0, 1e-6);
  EXPECT_FALSE(steps.by_hours);
  const auto hours = training_eta(199996, 1 / 24.0, 0.4, 100);
  EXPECT_NEAR(hours.seconds, 0.4 * 3600 - 100, 1e-9);
  EXPECT_TRUE(hours.by_hours);
  const auto few = training_eta(10, 1 / 24.0, 0.4, 100);  // 240 s of steps, 1340 s of hours
  EXPECT_NEAR(few.seconds, 240, 1e-9);
  EXPECT_FALSE(few.by_hours);
  EXPECT_EQ(training_eta(10, 1, 0.4, 2000).seconds, 0);  // past the limit: 0, not negative
  EXPECT_EQ(training_eta(0, 1, 0, 0).seconds, 0);
}

TEST(Train, LossDecreasesOnSyntheticLines) {
  auto c = small_config(tmpdir("decrease"));
  c.max_steps = 40;
  c.val_every = 40;
  c.aug.photometric = false;
  dlsd::train::run_training(c);
  // The training loss logged at step 40 (the mean over the steps since the last log) against a
  // fresh random model's loss on its first batch (a second, 1-step run with lr 1e-9). The
  // validation loss is not used: after 40 steps of batch 2 on 48^2 crops it still swings by
  // +-20% with float rounding alone (measured at step 40: 0.94, 1.07 and 1.34 for Winograd
  // kernels that agree to 1e-5), while the training loss halves in every variant (0.71-0.74 from
  // 1.49). A broken gradient would not lower it.
  auto last_row = [](const std::string& csv) {
    std::ifstream f(csv);
    std::string header, row, r;
    std::getline(f, header);
    while (std::getline(f, r)) row = r;
    double step, t, lr, train_loss, val_loss;
    char comma;
    std::istringstream ss(row);
    ss >> step >> comma >> t >> comma >> lr >> comma >> train_loss >> comma >> val_loss;
    return std::array<double, 3>{step, train_loss, val_loss};
  };
  const auto trained = last_row(c.out + ".log.csv");
  ASSERT_EQ(trained[0], 40);
  auto c0 = small_config(tmpdir("baseline"));
  c0.max_steps = 1;
  c0.val_every = 1;
  c0.lr = 1e-9;  // effectively untrained
  dlsd::train::run_training(c0);
  const auto untrained = last_row(c0.out + ".log.csv");
  ASSERT_EQ(untrained[0], 1);
  EXPECT_LT(trained[1], 0.8 * untrained[1]) << "trained " << trained[1] << " vs untrained " << untrained[1];
  EXPECT_TRUE(std::isfinite(trained[2]));
  EXPECT_TRUE(fs::exists(c.out + ".curves.png"));
}

TEST(Train, ResumeEqualsUninterrupted) {
  auto a = small_config(tmpdir("straight"));
  a.max_steps = 6;
  dlsd::train::run_training(a);
  auto b = small_config(tmpdir("resumed"));
  b.max_steps = 3;
  dlsd::train::run_training(b);
  b.max_steps = 6;
  b.resume = true;
  EXPECT_EQ(dlsd::train::run_training(b), 6);
  const auto wa = dlsd::net::load_weights(a.out + ".ckpt/weights.dlsd");
  const auto wb = dlsd::net::load_weights(b.out + ".ckpt/weights.dlsd");
  EXPECT_EQ(mean_abs_diff(wa, wb), 0.0);
}

// A run killed after logging a validation but before its next checkpoint: the resumed run
// logs that step again, and the CSV (and so the curves) must hold every step once.
TEST(Train, ResumeDropsLogRowsAfterTheCheckpoint) {
  auto c = small_config(tmpdir("resume_log"));
  c.max_steps = 3;
  c.val_every = 1;
  dlsd::train::run_training(c);  // rows 1-3, checkpoint at step 3
  std::ofstream(c.out + ".log.csv", std::ios::app) << "4,9.9,0.001,0.5,0.5,0.3,0.2\n";  // the lost row
  c.resume = true;
  c.max_steps = 5;
  EXPECT_EQ(dlsd::train::run_training(c), 5);
  std::ifstream f(c.out + ".log.csv");
  std::string row;
  std::vector<int> steps;
  std::getline(f, row);  // header
  while (std::getline(f, row)) steps.push_back(std::stoi(row));
  EXPECT_EQ(steps, (std::vector<int>{1, 2, 3, 4, 5}));
}

TEST(Train, RefusesToOverwriteAndRejectsBadConfig) {
  auto c = small_config(tmpdir("refuse"));
  c.max_steps = 1;
  dlsd::train::run_training(c);
  EXPECT_THROW(dlsd::train::run_training(c), dlsd::Error);  // OUT exists, no --resume
  c.overwrite = true;
  c.batch = 0;
  EXPECT_THROW(dlsd::train::run_training(c), dlsd::Error);
  auto e = small_config(tmpdir("empty"));
  fs::remove_all(e.gt);
  fs::create_directories(e.gt);
  EXPECT_THROW(dlsd::train::run_training(e), dlsd::Error);  // no GT files
}

// --snapshot-every N: the weights of every N-th step beside OUT (which keeps the best validation
// loss's), named in step order; a resumed run adds the later ones; a fresh run refuses to start
// over snapshots of an earlier one.
TEST(Train, SnapshotsHoldTheWeightsOfTheirStep) {
  using dlsd::train::snapshot_path;
  EXPECT_EQ(snapshot_path("runs/m.dlsd", 40), "runs/m.step000040.dlsd");
  EXPECT_EQ(snapshot_path("m", 1234567), "m.step1234567.dlsd");
  auto c = small_config(tmpdir("snapshots"));
  c.max_steps = 4;
  c.val_every = 100;  // validated at the last step only
  c.snapshot_every = 2;
  dlsd::train::run_training(c);
  ASSERT_TRUE(fs::exists(snapshot_path(c.out, 2)));
  ASSERT_TRUE(fs::exists(snapshot_path(c.out, 4)));
  EXPECT_FALSE(fs::exists(snapshot_path(c.out, 1)));
  const auto ckpt = dlsd::net::load_weights(c.out + ".ckpt/weights.dlsd");  // step 4
  EXPECT_EQ(mean_abs_diff(dlsd::net::load_weights(snapshot_path(c.out, 4)), ckpt), 0.0);
  EXPECT_GT(mean_abs_diff(dlsd::net::load_weights(snapshot_path(c.out, 2)), ckpt), 0.0);
  c.resume = true;
  c.max_steps = 6;
  EXPECT_EQ(dlsd::train::run_training(c), 6);
  EXPECT_TRUE(fs::exists(snapshot_path(c.out, 6)));
  // Without resume or overwrite, the snapshots of the earlier run are not replaced.
  fs::remove(c.out);
  fs::remove_all(c.out + ".ckpt");
  c.resume = false;
  try {
    dlsd::train::run_training(c);
    ADD_FAILURE() << "started over the snapshots";
  } catch (const dlsd::Error& e) {
    EXPECT_NE(std::string(e.what()).find("snapshot"), std::string::npos) << e.what();
  }
  c.snapshot_every = -1;
  c.overwrite = true;
  EXPECT_THROW(dlsd::train::run_training(c), dlsd::Error);
}

// `--resume --lr X` replaces the checkpoint's learning rate (a manual decay step); the CSV log
// records the rate of every validation.
TEST(Train, ResumeWithLearningRateOverride) {
  auto c = small_config(tmpdir("lr_override"));
  c.max_steps = 2;
  c.val_every = 1;
  dlsd::train::run_training(c);
  c.resume = true;
  c.max_steps = 4;
  c.lr = 1e-4;
  c.lr_override = true;
  EXPECT_EQ(dlsd::train::run_training(c), 4);
  std::ifstream f(c.out + ".log.csv");
  std::string row;
  std::vector<double> rates;
  std::getline(f, row);  // header
  while (std::getline(f, row)) {
    std::istringstream ss(row);
    double step, t, lr;
    char comma;
    ss >> step >> comma >> t >> comma >> lr;
    rates.push_back(lr);
  }
  ASSERT_EQ(rates.size(), 4u);
  EXPECT_DOUBLE_EQ(rates[1], 1e-3);
  EXPECT_DOUBLE_EQ(rates[2], 1e-4);
  EXPECT_DOUBLE_EQ(rates[3], 1e-4);
}

// --exclude (the development split): listed images are neither trained nor validated on, and
// a list that names no training image (paths relative to another root) is an input error.
TEST(Train, ExcludeKeepsTheListOutOfTraining) {
  auto c = small_config(tmpdir("exclude"));
  const fs::path list = fs::path(c.out).parent_path() / "dev.txt";
  std::ofstream(list) << "# development split\n\nimg1.png\n./img4.png  \nnot_here.png\n";
  EXPECT_EQ(dlsd::train::read_image_list(list.string()),
            (std::vector<std::string>{"img1.png", "img4.png", "not_here.png"}));
  std::vector<dlsd::train::Pair> pairs = dlsd::train::list_pairs(c.images, c.gt);
  ASSERT_EQ(pairs.size(), 6u);
  EXPECT_EQ(
      dlsd::train::exclude_pairs(pairs, c.images, dlsd::train::read_image_list(list.string()), "dev.txt"),
      2u);
  ASSERT_EQ(pairs.size(), 4u);
  for (const auto& p : pairs) {
    EXPECT_EQ(p.image.find("img1.png"), std::string::npos);
    EXPECT_EQ(p.image.find("img4.png"), std::string::npos);
  }
  std::vector<dlsd::train::Pair> all = dlsd::train::list_pairs(c.images, c.gt);
  EXPECT_THROW(dlsd::train::exclude_pairs(all, c.images, {"images/img1.png"}, "x"), dlsd::Error);
  // Images that exist but have no GT drop nothing and are no error (the development split
  // when `deeplsd gt` was run on the training part only).
  fs::remove(fs::path(c.gt) / dlsd::gt::gt_relative_path("img1.png"));
  std::vector<dlsd::train::Pair> no_gt = dlsd::train::list_pairs(c.images, c.gt);
  ASSERT_EQ(no_gt.size(), 5u);
  EXPECT_EQ(dlsd::train::exclude_pairs(no_gt, c.images, {"img1.png"}, "x"), 0u);
  EXPECT_EQ(no_gt.size(), 5u);
  // Through the trainer: a run excluding all six images has nothing left to train on.
  std::ofstream(list) << "img0.png\nimg1.png\nimg2.png\nimg3.png\nimg4.png\nimg5.png\n";
  c.exclude = list.string();
  c.max_steps = 1;
  EXPECT_THROW(dlsd::train::run_training(c), dlsd::Error);
  c.exclude = (fs::path(c.out).parent_path() / "missing.txt").string();
  EXPECT_THROW(dlsd::train::run_training(c), dlsd::Error);
}

// Synthetic scenes (issue 23): the DF is 0 on the drawn edges and the image's own gradient there
// is perpendicular to the AF (the labels are exact, whatever the blur and noise drawn); all three
// kinds come up; the trainer mixes them in (and rejects a fraction outside [0, 1]).
TEST(Train, SyntheticScenesAreExactlyLabelled) {
  std::mt19937_64 rng(5);
  std::array<int, 3> kinds{};
  for (int k = 0; k < 12; ++k) {
    const auto sc = dlsd::train::synthetic_scene(128, 16.0f, rng);
    ++kinds[std::size_t(sc.kind)];
    ASSERT_FALSE(sc.edges.empty());
    const auto& ex = sc.example;
    ASSERT_EQ(ex.image.width(), 128);
    // Energy of the Sobel gradient along the AF's edge direction (noise alone for exact labels)
    // against across it, over strong edge pixels (Sobel of the noise: about 28 per component).
    double along = 0, across = 0;
    int used = 0;
    for (int y = 2; y < 126; ++y)
      for (int x = 2; x < 126; ++x) {
        if (ex.df(x, y) > 0.3f) continue;
        auto I = [&](int dx, int dy) { return double(ex.image(x + dx, y + dy)); };
        const double gx = I(1, -1) + 2 * I(1, 0) + I(1, 1) - I(-1, -1) - 2 * I(-1, 0) - I(-1, 1);
        const double gy = I(-1, 1) + 2 * I(0, 1) + I(1, 1) - I(-1, -1) - 2 * I(0, -1) - I(1, -1);
        if (std::hypot(gx, gy) < 120) continue;  // a weak edge (noise-dominated) or a corner
        const double tx = std::cos(ex.af(x, y)), ty = std::sin(ex.af(x, y));
        along += (gx * tx + gy * ty) * (gx * tx + gy * ty);
        across += (gx * ty - gy * tx) * (gx * ty - gy * tx);
        ++used;
      }
    ASSERT_GT(used, 20) << "scene " << k;
    EXPECT_LT(along, 0.1 * across) << "scene " << k << " kind " << int(sc.kind);
  }
  for (int n : kinds) EXPECT_GT(n, 0);
  auto c = small_config(tmpdir("synthetic"));
  c.max_steps = 2;
  c.synthetic = 0.5;
  EXPECT_EQ(dlsd::train::run_training(c), 2);
  c.synthetic = 1.5;
  c.overwrite = true;
  EXPECT_THROW(dlsd::train::run_training(c), dlsd::Error);
}
