// bench_make_manhattan DIR [COUNT] [SEED]: synthetic Manhattan-world scenes with exact VPs in the
// York Urban layout (dlsd/eval/manhattan.hpp), for `deeplsd eval DIR`'s VP table (issue 23).
#include <cstdlib>
#include <exception>
#include <iostream>

#include "dlsd/eval/manhattan.hpp"

int main(int argc, char** argv) {
  if (argc < 2 || argc > 4) {
    std::cerr << "usage: bench_make_manhattan DIR [COUNT=30] [SEED=0]\n";
    return 1;
  }
  try {
    const int count = argc > 2 ? std::atoi(argv[2]) : 30;
    const unsigned long long seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 0;
    dlsd::eval::write_manhattan_set(argv[1], count, seed);
  } catch (const std::exception& e) {
    std::cerr << "bench_make_manhattan: " << e.what() << '\n';
    return 2;
  }
  return 0;
}
