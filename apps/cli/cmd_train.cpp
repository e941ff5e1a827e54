// deeplsd train: train the network on images with `deeplsd gt` pseudo ground truth.
#include "command.hpp"
#include "dlsd/error.hpp"
#include "dlsd/train/train.hpp"

namespace dlsd::cli {
namespace {

Register reg{
    "train", "Train the network on images + pseudo-GT (CPU engine), resumable", [](CLI::App& app) -> Runner {
      auto c = std::make_shared<train::TrainConfig>();
      auto width = std::make_shared<std::string>("tiny");
      app.add_option("--images", c->images, "training images folder (recursive)")->required();
      app.add_option("--gt", c->gt, "its `deeplsd gt` output folder")->required();
      app.add_option("--val", c->val_images, "validation images folder (default: every 20th training image)");
      app.add_option("--val-gt", c->val_gt, "validation GT folder (default: --gt)");
      app.add_option("-o,--output", c->out, "output model (.dlsd); checkpoint in OUT.ckpt, log OUT.log.csv")
          ->required();
      app.add_option("--exclude", c->exclude,
                     "image list (paths relative to --images) kept out of training: the development "
                     "split bench/dev/split.txt");
      app.add_option("--synthetic", c->synthetic,
                     "fraction of the examples drawn from exactly labelled synthetic scenes (polygons, "
                     "stripes, checkerboards; docs/train.md)")
          ->capture_default_str();
      app.add_option("--init", c->init, "initial weights (.dlsd) instead of a random initialisation");
      app.add_flag("--resume", c->resume, "continue from OUT.ckpt");
      app.add_flag("--overwrite", c->overwrite, "start over even if OUT exists");
      app.add_option("--width", *width, "tiny | full")->capture_default_str();
      app.add_option("--crop", c->aug.crop, "square crop side")->capture_default_str();
      app.add_option("--batch", c->batch, "batch size")->capture_default_str();
      app.add_option("--lr", c->lr, "Adam learning rate (with --resume: replaces the checkpoint's rate)")
          ->capture_default_str();
      app.add_option("--steps", c->max_steps, "stop after this many steps")->capture_default_str();
      app.add_option("--hours", c->max_hours, "stop after this wall time (0 = none)")->capture_default_str();
      app.add_option("--val-every", c->val_every, "steps between validations")->capture_default_str();
      app.add_option("--val-max", c->val_max, "validation images used")->capture_default_str();
      app.add_option("--patience", c->patience, "validations without improvement before lr / 10")
          ->capture_default_str();
      app.add_option("--checkpoint-minutes", c->checkpoint_minutes, "checkpoint interval")
          ->capture_default_str();
      app.add_option(
             "--snapshot-every", c->snapshot_every,
             "also write the current weights every N steps (m.dlsd -> m.step000400.dlsd), for selection "
             "on the development benchmark (OUT keeps the best validation loss; 0 = none)")
          ->capture_default_str();
      app.add_option("--seed", c->seed, "random seed")->capture_default_str();
      app.add_option("--threads", c->threads, "CPU threads (0 = all)")->capture_default_str();
      app.add_flag(
          "--no-homographic", [c](int64_t) { c->aug.homographic = false; }, "no homographic augmentation");
      app.add_flag(
          "--no-photometric", [c](int64_t) { c->aug.photometric = false; }, "no photometric augmentation");
      app.add_flag(
          "--fp32", [c](int64_t) { c->fp16 = false; }, "write OUT in fp32 (default fp16)");
      const CLI::Option* lr_opt = app.get_option("--lr");
      return [c, width, lr_opt]() {
        c->lr_override = lr_opt->count() > 0;
        if (*width == "tiny")
          c->net = net::NetConfig::tiny();
        else if (*width == "full")
          c->net = net::NetConfig::full();
        else
          fail(ErrorKind::Usage, "--width must be tiny or full");
        train::run_training(*c);
        return 0;
      };
    }};

}  // namespace
}  // namespace dlsd::cli
