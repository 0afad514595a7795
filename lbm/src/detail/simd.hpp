// The SIMD platform layer of the sweep: a block of cells is one 64-byte vector (8 doubles or
// 16 floats); these load, blend and store its lanes under a mask, and write whole cache lines
// with streaming stores. With AVX-512 they are single instructions; otherwise loops over the
// lanes that the compiler vectorises as it can. Nothing here knows of the lattice.
#pragma once

#include <cstdint>
#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace lbm::simd {

// Lanes of one 64-byte vector of T: the cells of a SIMD block.
template <class T>
constexpr int lanes = 64 / int(sizeof(T));

// Bits a..b-1 set (empty if b <= a).
inline unsigned lane_mask(int a, int b) { return b <= a ? 0u : (((1u << (b - a)) - 1u) << a); }


// Stores one cache line (64 bytes, 64-byte aligned) bypassing the caches, so that the sweep's
// writes do not first read the line they overwrite (write-allocate): the destination arrays are
// not read again before the next sweep, by which time they would have left the caches anyway.
template <class T>
inline void stream_line(T* d, const T* s) {
#if defined(__AVX512F__)
    if constexpr (sizeof(T) == 8)
        _mm512_stream_pd(reinterpret_cast<double*>(d), _mm512_loadu_pd(reinterpret_cast<const double*>(s)));
    else
        _mm512_stream_ps(reinterpret_cast<float*>(d), _mm512_loadu_ps(reinterpret_cast<const float*>(s)));
#elif defined(__AVX__)
    if constexpr (sizeof(T) == 8) {
        _mm256_stream_pd(reinterpret_cast<double*>(d), _mm256_loadu_pd(reinterpret_cast<const double*>(s)));
        _mm256_stream_pd(reinterpret_cast<double*>(d) + 4, _mm256_loadu_pd(reinterpret_cast<const double*>(s) + 4));
    } else {
        _mm256_stream_ps(reinterpret_cast<float*>(d), _mm256_loadu_ps(reinterpret_cast<const float*>(s)));
        _mm256_stream_ps(reinterpret_cast<float*>(d) + 8, _mm256_loadu_ps(reinterpret_cast<const float*>(s) + 8));
    }
#elif defined(__SSE2__)
    for (int k = 0; k < 4; ++k) {
        if constexpr (sizeof(T) == 8)
            _mm_stream_pd(reinterpret_cast<double*>(d) + 2 * k, _mm_loadu_pd(reinterpret_cast<const double*>(s) + 2 * k));
        else
            _mm_stream_ps(reinterpret_cast<float*>(d) + 4 * k, _mm_loadu_ps(reinterpret_cast<const float*>(s) + 4 * k));
    }
#else
    for (int l = 0; l < int(64 / sizeof(T)); ++l) d[l] = s[l];
#endif
}

// Lanes l of one cache line (64 bytes) with bit l of mask set are loaded from p (the others are
// zero; masked lanes are not read) or stored to p (masked lanes are left untouched).
template <class T>
inline void load_lanes(T* out, const T* p, unsigned mask) {
#if defined(__AVX512F__)
    if constexpr (sizeof(T) == 8)
        _mm512_storeu_pd(reinterpret_cast<double*>(out), _mm512_maskz_loadu_pd(__mmask8(mask), p));
    else
        _mm512_storeu_ps(reinterpret_cast<float*>(out), _mm512_maskz_loadu_ps(__mmask16(mask), p));
#else
    constexpr int W = 64 / int(sizeof(T));
    for (int l = 0; l < W; ++l) out[l] = (mask >> l) & 1u ? p[l] : T(0);
#endif
}
// Lanes l with bit l of mask set are loaded from p (masked lanes are not read), the others of
// out are kept.
template <class T>
inline void blend_lanes(T* out, const T* p, unsigned mask) {
#if defined(__AVX512F__)
    if constexpr (sizeof(T) == 8) {
        double* o = reinterpret_cast<double*>(out);
        _mm512_storeu_pd(o, _mm512_mask_loadu_pd(_mm512_loadu_pd(o), __mmask8(mask), p));
    } else {
        float* o = reinterpret_cast<float*>(out);
        _mm512_storeu_ps(o, _mm512_mask_loadu_ps(_mm512_loadu_ps(o), __mmask16(mask), p));
    }
#else
    constexpr int W = 64 / int(sizeof(T));
    for (int l = 0; l < W; ++l)
        if ((mask >> l) & 1u) out[l] = p[l];
#endif
}
// The lanes l (of the W = 64 / sizeof(T) from bits) whose bits[l] has bit i set, for each i.
template <class T>
inline void lanes_by_bit(const std::uint32_t* bits, unsigned (&out)[19]) {
    constexpr int W = 64 / int(sizeof(T));
#if defined(__AVX512F__) && defined(__AVX512VL__)
    if constexpr (W == 16) {
        const __m512i v = _mm512_loadu_si512(bits);
        for (int i = 0; i < 19; ++i) out[i] = _mm512_test_epi32_mask(v, _mm512_set1_epi32(int(1u << i)));
    } else {
        const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(bits));
        for (int i = 0; i < 19; ++i) out[i] = _mm256_test_epi32_mask(v, _mm256_set1_epi32(int(1u << i)));
    }
#else
    for (int i = 0; i < 19; ++i) {
        out[i] = 0;
        for (int l = 0; l < W; ++l) out[i] |= ((bits[l] >> i) & 1u) << l;
    }
#endif
}
// Lanes with bit l of m1 set from p1, of m2 from p2 and of m3 from p3 (disjoint masks), the
// others zero: a block of cells that spans the end of one row and the start of the next.
template <class T>
inline void load_lanes3(T* out, const T* p1, unsigned m1, const T* p2, unsigned m2, const T* p3,
                        unsigned m3) {
#if defined(__AVX512F__)
    if constexpr (sizeof(T) == 8) {
        __m512d v = _mm512_maskz_loadu_pd(__mmask8(m1), p1);
        v = _mm512_mask_loadu_pd(v, __mmask8(m2), p2);
        _mm512_storeu_pd(reinterpret_cast<double*>(out), _mm512_mask_loadu_pd(v, __mmask8(m3), p3));
    } else {
        __m512 v = _mm512_maskz_loadu_ps(__mmask16(m1), p1);
        v = _mm512_mask_loadu_ps(v, __mmask16(m2), p2);
        _mm512_storeu_ps(reinterpret_cast<float*>(out), _mm512_mask_loadu_ps(v, __mmask16(m3), p3));
    }
#else
    constexpr int W = 64 / int(sizeof(T));
    for (int l = 0; l < W; ++l)
        out[l] = (m1 >> l) & 1u ? p1[l] : ((m2 >> l) & 1u ? p2[l] : ((m3 >> l) & 1u ? p3[l] : T(0)));
#endif
}
template <class T>
inline void store_lanes(T* p, const T* in, unsigned mask) {
#if defined(__AVX512F__)
    if constexpr (sizeof(T) == 8)
        _mm512_mask_storeu_pd(p, __mmask8(mask), _mm512_loadu_pd(reinterpret_cast<const double*>(in)));
    else
        _mm512_mask_storeu_ps(p, __mmask16(mask), _mm512_loadu_ps(reinterpret_cast<const float*>(in)));
#else
    constexpr int W = 64 / int(sizeof(T));
    for (int l = 0; l < W; ++l)
        if ((mask >> l) & 1u) p[l] = in[l];
#endif
}

// Orders this thread's streaming stores before whatever follows (the end of the sweep).
inline void fence_streams() {
#if defined(__SSE2__)
    _mm_sfence();
#endif
}

}  // namespace lbm::simd
