// Fuzzing driver for the byte parsers of dlsd_net (parse_torch_checkpoint, parse_weights, the
// internal unpickler). Every input must end in a valid result or a dlsd::Error: anything else
// (a crash, another exception, a sanitizer report) is a bug.
//
//   fuzz_net_parsers FILE...                 replay inputs (e.g. crashes found by a fuzzer)
//   fuzz_net_parsers --mutate N SEED FILE... N random mutations (truncate, flip, overwrite,
//                                            insert, delete) of the given seed files
// With clang, `-fsanitize=fuzzer` builds use LLVMFuzzerTestOneInput directly (define
// DLSD_LIBFUZZER). Best run from a build with -DDLSD_SANITIZE="address;undefined".
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd/net/torch_checkpoint.hpp"
#include "dlsd/net/weights_io.hpp"
#include "pickle.hpp"

namespace {

// Returns true when the input parsed, false on a dlsd::Error.
bool parse_one(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> b(data, size);
  bool ok = false;
  for (int which = 0; which < 3; ++which) {
    try {
      if (which == 0) (void)dlsd::net::parse_torch_checkpoint(b, "fuzz");
      if (which == 1) (void)dlsd::net::parse_weights(b, "fuzz");
      if (which == 2) (void)dlsd::net::detail::unpickle(b, "fuzz");
      ok = true;
    } catch (const dlsd::Error&) {
    }
  }
  return ok;
}

std::vector<uint8_t> mutate(std::vector<uint8_t> b, std::mt19937_64& rng) {
  if (b.empty()) return b;
  switch (rng() % 5) {
    case 0:
      b.resize(rng() % (b.size() + 1));
      break;
    case 1:
      for (int k = 0; k < 1 + int(rng() % 6); ++k) b[rng() % b.size()] ^= uint8_t(1u << (rng() % 8));
      break;
    case 2:
      for (int k = 0; k < 1 + int(rng() % 6); ++k) b[rng() % b.size()] = uint8_t(rng());
      break;
    case 3:
      b.insert(b.begin() + std::ptrdiff_t(rng() % b.size()), rng() % 64, uint8_t(rng()));
      break;
    default: {
      const size_t p = rng() % b.size(), n = std::min<size_t>(b.size() - p, rng() % 64);
      b.erase(b.begin() + std::ptrdiff_t(p), b.begin() + std::ptrdiff_t(p + n));
    }
  }
  return b;
}

}  // namespace

#ifdef DLSD_LIBFUZZER
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  parse_one(data, size);
  return 0;
}
#else
int main(int argc, char** argv) {
  int first = 1;
  long iterations = 0;
  uint64_t seed = 1;
  if (argc >= 4 && std::string(argv[1]) == "--mutate") {
    iterations = std::atol(argv[2]);
    seed = std::strtoull(argv[3], nullptr, 10);
    first = 4;
  }
  if (first >= argc) {
    std::fprintf(stderr, "usage: %s [--mutate N SEED] FILE...\n", argv[0]);
    return 1;
  }
  std::vector<std::vector<uint8_t> > inputs;
  for (int i = first; i < argc; ++i) inputs.push_back(dlsd::net::read_file_bytes(argv[i]));
  long parsed = 0, rejected = 0;
  if (iterations == 0) {
    for (const auto& b : inputs) (parse_one(b.data(), b.size()) ? parsed : rejected)++;
  } else {
    std::mt19937_64 rng(seed);
    for (long it = 0; it < iterations; ++it) {
      const auto b = mutate(inputs[size_t(it) % inputs.size()], rng);
      (parse_one(b.data(), b.size()) ? parsed : rejected)++;
    }
  }
  std::printf("%ld inputs parsed by some parser, %ld rejected by all with dlsd::Error\n", parsed, rejected);
  return 0;
}
#endif
