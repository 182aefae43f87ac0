// Integer dot products for the fixed-point kernels: int16 x int16 summed exactly in int64.
// Precondition (checked by the callers' formats): |a[i]|, |b[i]| < 2^14, so a product is
// below 2^28, a pair below 2^29, and eight products below 2^31 in an int32 lane. SSE2
// (x86_64) does 8 multiply-adds per instruction with pmaddwd, NEON (arm64; armhf builds
// that enable it) 4 with vmlal; only the last n mod 8 (SSE2) or n mod 4 (NEON) run scalar.
// The scalar loop is the reference and the path elsewhere (Debian's armhf baseline has no
// NEON). All paths give the same integer, exactly.
#pragma once

#include <cstddef>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#elif defined(__ARM_NEON)
#include <arm_neon.h>
#endif

namespace eriface {

inline int64_t dotScalar(const int16_t* a, const int16_t* b, size_t n) {
  int64_t acc = 0;
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    int32_t s = 0;
    for (size_t k = 0; k < 8; ++k) s += static_cast<int32_t>(a[i + k]) * static_cast<int32_t>(b[i + k]);
    acc += s;
  }
  for (; i < n; ++i) acc += static_cast<int32_t>(a[i]) * static_cast<int32_t>(b[i]);
  return acc;
}

inline int64_t dot(const int16_t* a, const int16_t* b, size_t n) {
#if defined(__SSE2__)
  // Blocks of 8 (one pmaddwd: pairs below 2^29 per int32 lane), four blocks summed in int32
  // lanes (below 2^31 by the precondition) before they widen into the int64 total; the
  // blocks of 8 after the last 32 too.
  const __m128i zero = _mm_setzero_si128();
  __m128i total = zero;  // two int64 lanes
  auto madd = [&](size_t k) {
    return _mm_madd_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + k)),
                          _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + k)));
  };
  auto widen = [&](__m128i s) {  // sign-extend the four int32 lanes to int64 and add
    const __m128i sign = _mm_cmpgt_epi32(zero, s);
    total = _mm_add_epi64(total, _mm_add_epi64(_mm_unpacklo_epi32(s, sign), _mm_unpackhi_epi32(s, sign)));
  };
  size_t i = 0;
  for (; i + 32 <= n; i += 32)
    widen(_mm_add_epi32(_mm_add_epi32(madd(i), madd(i + 8)), _mm_add_epi32(madd(i + 16), madd(i + 24))));
  if (i + 8 <= n) {  // at most three blocks of 8 are left
    __m128i s = madd(i);
    for (i += 8; i + 8 <= n; i += 8) s = _mm_add_epi32(s, madd(i));
    widen(s);
  }
  alignas(16) int64_t parts[2];
  _mm_store_si128(reinterpret_cast<__m128i*>(parts), total);
  return parts[0] + parts[1] + dotScalar(a + i, b + i, n - i);
#elif defined(__ARM_NEON)
  // Blocks of 4 (one vmlal), eight summed per int32 lane (below 2^31 by the precondition)
  // before they widen into the int64 total; the blocks of 4 after the last 32 too.
  int64x2_t total = vdupq_n_s64(0);
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    int32x4_t s = vmull_s16(vld1_s16(a + i), vld1_s16(b + i));
    for (size_t k = 4; k < 32; k += 4) s = vmlal_s16(s, vld1_s16(a + i + k), vld1_s16(b + i + k));
    total = vpadalq_s32(total, s);  // widen pairwise to int64 and accumulate
  }
  if (i + 4 <= n) {  // at most seven blocks of 4 are left
    int32x4_t s = vmull_s16(vld1_s16(a + i), vld1_s16(b + i));
    for (i += 4; i + 4 <= n; i += 4) s = vmlal_s16(s, vld1_s16(a + i), vld1_s16(b + i));
    total = vpadalq_s32(total, s);
  }
  return vgetq_lane_s64(total, 0) + vgetq_lane_s64(total, 1) + dotScalar(a + i, b + i, n - i);
#else
  return dotScalar(a, b, n);
#endif
}

}  // namespace eriface
