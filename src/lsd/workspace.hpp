// Reusable buffers of one detection (shared by both implementations, see internal.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <new>
#include <utility>
#include <vector>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "dlsd/lsd/lsd.hpp"

namespace dlsd::lsd {

namespace detail {

// Allocator for the per-pixel buffers: blocks of 2 MiB and more are 2 MiB aligned and advised
// to use transparent huge pages (Linux), which cuts the TLB misses of the random accesses of
// region growing and the page faults of first use. Speed only.
template <class T>
struct HugeAlloc {
  using value_type = T;
  HugeAlloc() = default;
  template <class U>
  HugeAlloc(const HugeAlloc<U>&) {}
  T* allocate(std::size_t n) {
    constexpr std::size_t kHuge = std::size_t(2) << 20;
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kHuge) return static_cast<T*>(::operator new(bytes));
    void* p = std::aligned_alloc(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
    if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p, bytes, MADV_HUGEPAGE);
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) {
    if (n * sizeof(T) < (std::size_t(2) << 20))
      ::operator delete(p);
    else
      std::free(p);
  }
  template <class U>
  bool operator==(const HugeAlloc<U>&) const {
    return true;
  }
};
template <class T>
using Buf = std::vector<T, HugeAlloc<T>>;

// HugeAlloc whose resize leaves the elements uninitialised: for the region buffer, sized for
// the whole image but written before it is read and mostly never reached, whose untouched pages
// then take no memory.
template <class T>
struct UninitAlloc : HugeAlloc<T> {
  template <class U>
  struct rebind {
    using other = UninitAlloc<U>;
  };
  UninitAlloc() = default;
  template <class U>
  UninitAlloc(const UninitAlloc<U>&) {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};

// Rectangle of a line-support region (IPOL 2012, section "Rectangle approximation").
struct Rect {
  double x1, y1, x2, y2;  // end points of the central line
  double width;
  double x, y;    // centre
  double theta;   // angle
  double dx, dy;  // (cos, sin) of theta
  double prec;    // tolerance angle
  double p;       // probability of a point being aligned (prec / pi)
};

struct Pt {
  int x, y;
};
using RegionBuf = std::vector<Pt, UninitAlloc<Pt>>;
inline constexpr int kStrip = 32;  // rows per strip of the pseudo-ordering's first pass
struct OrderBuffers {              // pseudo-ordering scratch (gradient.cpp)
  std::vector<std::uint32_t> bin_start, hist;
  Buf<std::uint16_t> key_t;  // bin key per seed candidate, column-major
  Buf<std::uint16_t> strip;  // keys of kStrip rows, row-major
};
// An external field as lsd.cpp hands it to core.cpp (checked, contiguous rows of w x h).
struct FieldPlanes {
  int w = 0, h = 0;
  const float* mag = nullptr;
  const float* ang = nullptr;
  // With grad_nfa, the image whose gradient the NFA counts alignment in (w x h float rows) and
  // its `used`-style words (kNoAngle, angle codes; lsd::NfaGradient); null without.
  const float* nfa_img = nullptr;
  const std::uint16_t* nfa_words = nullptr;
  bool nfa_pytlsd = true;  // the window of that gradient
  double nfa_offset = 0;   // GradientField::nfa_offset
  // GradientField::second: the second validation's gradient (null without) and its settings.
  const float* nfa2_img = nullptr;
  const std::uint16_t* nfa2_words = nullptr;
  bool nfa2_pytlsd = true;
  double nfa2_offset = 0;
  double second_min_length = 0;
  double second_short_log_nfa = std::numeric_limits<double>::infinity();
  bool defer_short = false;  // GradientField::defer_short
  // All defined angles lie in [-pi, 2pi]: region growing may use their unit vectors (region.cpp).
  bool units = false;
};
}  // namespace detail

struct Workspace {
  detail::Buf<double> img, aux, scaled;  // classic: input as double, x-filtered, sub-sampled
  detail::Buf<double> mag;               // classic: gradient magnitudes
  detail::Buf<double> unit;              // classic: level-line unit vectors (cos, sin)
  detail::Buf<std::uint16_t> nwords;     // external field: the image gradient's words (grad_nfa)
  detail::Buf<float> fmag, fang, fimg;   // external field: copies of padded input views only
  detail::OrderBuffers order;
  detail::Buf<std::uint32_t> list;
  detail::Buf<std::uint16_t> used;  // state and angle code per pixel (internal.hpp)
  detail::RegionBuf reg;
  std::vector<detail::Rect> cands;  // candidates awaiting rect_improve + NFA
  std::vector<char> cand_second;    // per candidate: the second validation accepted it
  std::vector<double> cand_nfa;
  std::vector<double> log_fact[2];  // log Gamma(i + 1) tables of the generic and FMA builds
};

}  // namespace dlsd::lsd
