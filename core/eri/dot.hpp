// Integer dot products for the fixed-point kernels: int16 x int16 summed exactly in int64.
// Precondition (checked by the callers' formats): |a[i]|, |b[i]| < 2^14, so a product is
// below 2^28, a pair below 2^29, and eight products below 2^31 in an int32 lane. SSE2
// (x86_64) does 8 multiply-adds per instruction with pmaddwd, NEON (arm64; armhf builds
// that enable it) 4 with vmlal; the scalar loop is the reference and the path elsewhere
// (Debian's armhf baseline has no NEON). All paths give the same integer, exactly.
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
  int64_t acc = 0;
  size_t i = 0;
  const __m128i zero = _mm_setzero_si128();
  for (; i + 32 <= n; i += 32) {
    // Four pmaddwd results per int32 lane: below 2^31 by the precondition.
    __m128i s = _mm_madd_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i)),
                               _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i)));
    for (size_t k = 8; k < 32; k += 8)
      s = _mm_add_epi32(s, _mm_madd_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i + k)),
                                          _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i + k))));
    // Sign-extend the four int32 lanes to int64 and add.
    const __m128i sign = _mm_cmpgt_epi32(zero, s);
    const __m128i lo = _mm_unpacklo_epi32(s, sign), hi = _mm_unpackhi_epi32(s, sign);
    const __m128i sum = _mm_add_epi64(lo, hi);
    alignas(16) int64_t parts[2];
    _mm_store_si128(reinterpret_cast<__m128i*>(parts), sum);
    acc += parts[0] + parts[1];
  }
  return acc + dotScalar(a + i, b + i, n - i);
#elif defined(__ARM_NEON)
  int64_t acc = 0;
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    // Eight products per int32 lane: below 2^31 by the precondition.
    int32x4_t s = vmull_s16(vld1_s16(a + i), vld1_s16(b + i));
    for (size_t k = 4; k < 32; k += 4) s = vmlal_s16(s, vld1_s16(a + i + k), vld1_s16(b + i + k));
    const int64x2_t p = vpaddlq_s32(s);  // widen pairwise to int64
    acc += vgetq_lane_s64(p, 0) + vgetq_lane_s64(p, 1);
  }
  return acc + dotScalar(a + i, b + i, n - i);
#else
  return dotScalar(a, b, n);
#endif
}

}  // namespace eriface
