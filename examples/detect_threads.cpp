// Several threads, one copy of the weights: the model is loaded once and every thread makes
// its own Detector on it (a Detector is not thread-safe; the Model is immutable).
//   example_detect_threads photo1.jpg photo2.jpg ...
#include <cstdio>
#include <exception>
#include <string>
#include <thread>
#include <vector>

#include "dlsd/detector/detector.hpp"
#include "dlsd/io/image_io.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s IMAGE...\n", argv[0]);
    return 1;
  }
  try {
    const auto model = dlsd::Model::load();  // the bundled model, read once
    std::vector<std::size_t> counts(std::size_t(argc - 1));
    std::vector<std::string> errors(counts.size());
    std::vector<std::thread> pool;
    for (std::size_t i = 0; i < counts.size(); ++i)
      pool.emplace_back([&, i] {
        try {
          dlsd::DetectorOptions opt;
          opt.threads = 1;
          dlsd::Detector detector(opt, model);
          counts[i] = detector.detect(dlsd::io::load_gray(argv[i + 1]).view()).lines.size();
        } catch (const std::exception& e) {
          errors[i] = e.what();
        }
      });
    for (auto& t : pool) t.join();
    for (std::size_t i = 0; i < counts.size(); ++i) {
      if (!errors[i].empty()) {
        std::fprintf(stderr, "error: %s\n", errors[i].c_str());
        return 2;
      }
      std::printf("%s: %zu segments\n", argv[i + 1], counts[i]);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}
