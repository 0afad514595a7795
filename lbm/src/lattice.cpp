// Implementation of the D3Q19 lattice (see lattice.hpp for the scheme and its boundary rules).
#include "lbm/lattice.hpp"

#include <algorithm>
#include <atomic>
#include <iterator>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <limits>
#include <new>
#include <sstream>
#if defined(__SSE2__)
#include <immintrin.h>
#endif
#include <unistd.h>
#include <sys/mman.h>

#include "lbm/errors.hpp"
#include "lbm/psc.hpp"
#include "lbm/vtk.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace lbm {

namespace {

using L = D3Q19;
constexpr int Q = L::Q;

constexpr std::uint8_t kSolid = 1;  // cell is solid: not updated, links into it bounce back
constexpr std::uint8_t kSlow = 2;   // cell has links with rules: a closed upstream cell, a wall or a pressure face (kFace)
constexpr std::uint8_t kWrapX = 4;  // cell has links that wrap around a periodic x axis (kSlow too if it has closed neighbours)
constexpr std::uint8_t kCoupled = 8;  // partially saturated cell: collision with the solid term
constexpr std::uint8_t kInterior = 16;  // inside a sphere, all neighbours fully covered: skipped
constexpr std::uint8_t kClosed = kSolid | kInterior;  // not updated; links from it bounce back
constexpr std::uint8_t kFace = 32;  // with kSlow: a link crosses a pressure face (wall links are in the masks)

// Allocator of 64-byte aligned storage (one cache line, one AVX-512 vector), so that the
// population arrays can be written with aligned streaming stores. Arrays of 4 MiB or more are
// also asked to be backed by 2 MiB pages (transparent huge pages, madvise): the sweep's 38
// population streams, and the records and moments next to them, then cross a page boundary,
// where the hardware prefetchers stop and a TLB entry is needed, 512 times less often (side
// by side in development runs, 120^3, 2 threads: plain fluid in double 7-14% faster, the
// packing 0-5%). Each such array starts a different multiple of 64 bytes into its first huge
// page, so that the arrays' streams do not share their 4 KiB offsets; the address of the
// allocation sits in the 8 bytes before the array.
template <class T>
struct LineAligned {
    using value_type = T;
    static constexpr size_t kHuge = size_t(2) << 20;
    LineAligned() = default;
    template <class U>
    LineAligned(const LineAligned<U>&) {}
    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes < 2 * kHuge) return static_cast<T*>(::operator new(bytes, std::align_val_t(64)));
        static std::atomic<unsigned> count{0};
        const size_t off = 64 * (1 + (7 * count++) % 60);
        char* raw = static_cast<char*>(::operator new(bytes + off, std::align_val_t(kHuge)));
#if defined(MADV_HUGEPAGE)
        madvise(raw, (bytes + off) / kHuge * kHuge, MADV_HUGEPAGE);  // a hint: failure is harmless
#endif
        reinterpret_cast<void**>(raw + off)[-1] = raw;
        return reinterpret_cast<T*>(raw + off);
    }
    void deallocate(T* p, size_t n) {
        if (n * sizeof(T) < 2 * kHuge) {
            ::operator delete(p, std::align_val_t(64));
        } else {
            ::operator delete(reinterpret_cast<void**>(p)[-1], std::align_val_t(kHuge));
        }
    }
    template <class U>
    bool operator==(const LineAligned<U>&) const { return true; }
    template <class U>
    bool operator!=(const LineAligned<U>&) const { return false; }
};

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

// Size of the last-level cache in bytes (32 MiB if the system does not say).
// The largest cache that the first CPU shares with others, from sysfs (the cache that the
// lattice's threads actually have). sysconf(_SC_LEVEL3_CACHE_SIZE) is not used first: glibc reports
// the level-3 cache of the whole package there, ten times too large on a virtualised 2-core slice
// of a Zen 4 (320 MiB instead of the 32 MiB that its cores see), which left lattices of up to
// 320 MiB of populations without streaming stores. Read once (it is asked at every geometry
// update).
long read_last_level_cache_bytes() {
    long best_level = 0, best = -1;
    for (int k = 0; k < 8; ++k) {
        const std::string dir = "/sys/devices/system/cpu/cpu0/cache/index" + std::to_string(k) + "/";
        std::FILE* fl = std::fopen((dir + "level").c_str(), "r");
        if (!fl) break;
        long level = 0;
        const bool ok = std::fscanf(fl, "%ld", &level) == 1;
        std::fclose(fl);
        std::FILE* fs = std::fopen((dir + "size").c_str(), "r");
        if (!fs) continue;
        long size = 0;
        char unit = 0;
        const int got = std::fscanf(fs, "%ld%c", &size, &unit);
        std::fclose(fs);
        if (!ok || got < 1 || size <= 0) continue;
        if (got == 2 && (unit == 'K' || unit == 'k')) size <<= 10;
        if (got == 2 && (unit == 'M' || unit == 'm')) size <<= 20;
        if (level > best_level) best_level = level, best = size;
    }
    if (best > 0) return best;
#ifdef _SC_LEVEL3_CACHE_SIZE
    best = sysconf(_SC_LEVEL3_CACHE_SIZE);
    if (best <= 0) best = sysconf(_SC_LEVEL2_CACHE_SIZE);
#endif
    return best > 0 ? best : 32L << 20;
}

long last_level_cache_bytes() {
    static const long bytes = read_last_level_cache_bytes();
    return bytes;
}

// Orders this thread's streaming stores before whatever follows (the end of the sweep).
inline void fence_streams() {
#if defined(__SSE2__)
    _mm_sfence();
#endif
}

const char* axis_name(int a) { return a == 0 ? "x" : (a == 1 ? "y" : "z"); }

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(6);
    s << v;
    return s.str();
}

// c_a v_a for a lattice direction c (components -1, 0 or 1, known at compile time once the
// direction loops are unrolled): the zero components are left out rather than multiplied (a
// product with 0 is not folded away, since 0 * inf is not 0).
template <class T>
inline T cdot(int cx, int cy, int cz, T vx, T vy, T vz) {
    T s = T(0);
    if (cx) s = cx > 0 ? vx : -vx;
    if (cy) s = cy > 0 ? s + vy : s - vy;
    if (cz) s = cz > 0 ? s + vz : s - vz;
    return s;
}

// The solid term of a block of partially saturated cells (paper Eq. 8 with Eq. 9 and Eq. 10),
// summed over the spheres s that cover each cell, with weights B_s (sum B):
//   sum_s B_s Omega^s_i = B (f_opp(i) - f^eq_opp(i)(rho, u) - f_i) + sum_s B_s f^eq_i(rho, v_s,i),
// v_s,i = u_s + omega_s x c_i / 2 the sphere's velocity at the link midpoint. Since
// c_i . (omega x c_i) = 0 and v_s,i^2 = u_s^2 + c_i . (u_s x omega_s) + |omega_s x c_i|^2 / 4,
//   sum_s B_s f^eq_i(v_s,i) = w_i [B drho + rho (c_i . L + c_i . T c_i - S - |c_i|^2 R)]
// with L = sum B_s (3 u_s - 1.5 u_s x omega_s), T = sum B_s (4.5 u_s u_s + 0.375 omega_s omega_s),
// S = sum B_s 1.5 u_s^2 and R = sum B_s 0.375 omega_s^2: one evaluation per direction whatever
// the number of spheres. The isotropic mass correction w_i (rho - sum_i f^eq_i(v_s,i)) of
// per-link velocities is, summed over i, rho |omega_s|^2 / 4 for each sphere: w_i rho Mc with
// Mc = sum B_s |omega_s|^2 / 4. S and Mc only enter as Mc - S, which is R - tr(T) / 3 (since
// tr T = 3 S + R and Mc = (2/3) R), so neither is stored: MS = R - tr(T) / 3 is computed from
// the rounded T and R, and the solid term then conserves mass to round-off. (The per-sphere
// momentum, also closed form, is in reduce_particle_forces.)
template <class T, int W>
struct SolidTerm {
    T B[W];
    T L[3][W];
    T Txx[W], Tyy[W], Tzz[W], Txy[W], Txz[W], Tyz[W];
    T R[W], MS[W];  // MS = Mc - S
    // Out: the cell's rho - 1 and sum c_i f_i (before collision).
    T drho[W], j[3][W];
};

// The collision of a block of W cells (paper Eq. 1 for BGK; TRT otherwise) with Guo's
// second-order forcing. Populations are shifted (f~ = f - w). The pair form below is TRT; BGK is
// the case omega_minus == omega_plus. With forcing, the velocity is u = (sum c f + F/2) / rho
// and the source term S_i = (1 - omega/2) w_i [3 (c_i - u).F + 9 (c_i.u)(c_i.F)] is split into
// its symmetric part (relaxed with omega_plus) and antisymmetric part (omega_minus).
// Every operation is a loop over the W lanes, which the compiler turns into SIMD instructions
// (W = 1 is the scalar collision of the general path). F is the force per volume of each lane.
// Returns the number of lanes whose density is outside (lo, hi) or not finite.
template <class T, bool Forced, int W>
__attribute__((always_inline)) inline int collide(T (&f)[Q][W], T om_p, T om_m, const T (&F)[3][W], T lo, T hi) {
    T drho[W], rho[W], ux[W], uy[W], uz[W], usq15[W], uF3[W];
    for (int l = 0; l < W; ++l) drho[l] = f[0][l];
#pragma GCC unroll 18
    for (int i = 1; i < Q; ++i)
        for (int l = 0; l < W; ++l) drho[l] += f[i][l];
    int bad = 0;
    for (int l = 0; l < W; ++l) {
        const T jx = f[1][l] - f[2][l] + f[7][l] - f[8][l] + f[9][l] - f[10][l] + f[11][l] -
                     f[12][l] + f[13][l] - f[14][l];
        const T jy = f[3][l] - f[4][l] + f[7][l] - f[8][l] - f[9][l] + f[10][l] + f[15][l] -
                     f[16][l] + f[17][l] - f[18][l];
        const T jz = f[5][l] - f[6][l] + f[11][l] - f[12][l] - f[13][l] + f[14][l] + f[15][l] -
                     f[16][l] - f[17][l] + f[18][l];
        rho[l] = T(1) + drho[l];
        bad += ((rho[l] > lo) & (rho[l] < hi)) ? 0 : 1;  // no branch: the loop stays SIMD
        const T inv_rho = T(1) / rho[l];
        if constexpr (Forced) {
            ux[l] = (jx + T(0.5) * F[0][l]) * inv_rho;
            uy[l] = (jy + T(0.5) * F[1][l]) * inv_rho;
            uz[l] = (jz + T(0.5) * F[2][l]) * inv_rho;
            uF3[l] = T(3) * (ux[l] * F[0][l] + uy[l] * F[1][l] + uz[l] * F[2][l]);
        } else {
            ux[l] = jx * inv_rho;
            uy[l] = jy * inv_rho;
            uz[l] = jz * inv_rho;
            uF3[l] = T(0);
        }
        usq15[l] = T(1.5) * (ux[l] * ux[l] + uy[l] * uy[l] + uz[l] * uz[l]);
    }
    const T sp = T(1) - T(0.5) * om_p;  // (1 - omega+/2)
    const T sm = T(1) - T(0.5) * om_m;  // (1 - omega-/2)
    {
        const T w0 = T(L::w[0]);
        for (int l = 0; l < W; ++l) {
            const T eq0 = w0 * (drho[l] - rho[l] * usq15[l]);
            T d0 = -om_p * (f[0][l] - eq0);
            if constexpr (Forced) d0 -= sp * w0 * uF3[l];
            f[0][l] += d0;
        }
    }
#pragma GCC unroll 9
    for (int k = 1; k <= 9; ++k) {
        const int i = 2 * k - 1;
        const int o = 2 * k;
        const T w = T(L::w[i]);
        const int cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
        for (int l = 0; l < W; ++l) {
            const T cu = cdot(cx, cy, cz, ux[l], uy[l], uz[l]);
            const T eqp = w * (drho[l] + rho[l] * (T(4.5) * cu * cu - usq15[l]));
            const T eqm = w * rho[l] * T(3) * cu;
            const T fp = T(0.5) * (f[i][l] + f[o][l]);
            const T fm = T(0.5) * (f[i][l] - f[o][l]);
            T dp = -om_p * (fp - eqp);
            T dm = -om_m * (fm - eqm);
            if constexpr (Forced) {
                const T cF = cdot(cx, cy, cz, F[0][l], F[1][l], F[2][l]);
                dp += sp * w * (T(9) * cu * cF - uF3[l]);
                dm += sm * w * T(3) * cF;
            }
            f[i][l] += dp + dm;
            f[o][l] += dp - dm;
        }
    }
    return bad;
}

// The collision of a block of W partially saturated cells: the same update as collide<>
// followed by the solid term (paper Eq. 8 with SolidTerm), in a form with fewer operations per
// direction. Per direction pair (i, o = opp(i)), with fp, fm the pair's symmetric and
// antisymmetric parts, the update f_i* = f_i + (1 - B) Omega^f_i + sum_s B_s Omega^s_i is
//   fp* = (1 - a) fp + w (K_|c|^2 + c . M c),  fm* = (1 - (1 - B) om_m - 2 B) fm + w c . V,
// a = (1 - B) om_p, the per-lane terms collected once per cell (every term of the pair is a
// constant, linear or quadratic in c):
//   K_n = (a - B)(drho - rho 1.5 u^2) - (1 - B) sp 3 u.F + B drho + rho MS - n rho R,
//   M = 4.5 (a - B) rho u u + 9 (1 - B) sp sym(u F) + rho T,
//   V = 3 rho ((1 - B) om_m + B) u + 3 (1 - B) sm F + rho L,
// sp = 1 - om_p / 2, sm = 1 - om_m / 2 (Guo's forcing, F the force per volume of each lane).
// The rest population is f0* = (1 - a) f0 + w0 K_0. This is the expanded form of
//   fp* = fp + (1 - B) dp - B eqp + w (E + c.T c),  fm* = fm + (1 - B) dm + B (eqm - 2 fm) + w c.L
// (E = B drho + rho (MS - |c|^2 R), T and L scaled by rho, see SolidTerm), with dp, dm the fluid
// collision's pair parts and eqp, eqm those of f^eq(rho, u) (see collide). Each direction pair
// then costs 6 to 8 operations (8 to 10 flops) instead of about 35, and the per-lane terms
// about 130 flops per cell:
// the packing's sweep, whose time followed its arithmetic more than its memory traffic, got
// faster (`bash bench/side_by_side.sh d22a1ce`, 120^3, 2 threads: packing 115 -> 130 MLUPS in
// float, 73 -> 79 in double). The result differs from the unexpanded form by round-off only.
// Returns the number of lanes whose density is outside (lo, hi) or not finite; st.drho and st.j
// receive the cell's rho - 1 and sum c_i f_i before collision.
template <class T, bool Forced, int W>
__attribute__((always_inline)) inline int collide_partial(T (&f)[Q][W], T om_p, T om_m, const T (&F)[3][W], T lo,
                                                          T hi, SolidTerm<T, W>& st) {
    T rho[W], u[3][W];
    for (int l = 0; l < W; ++l) st.drho[l] = f[0][l];
#pragma GCC unroll 18
    for (int i = 1; i < Q; ++i)
        for (int l = 0; l < W; ++l) st.drho[l] += f[i][l];
    int bad = 0;
    for (int l = 0; l < W; ++l) {
        st.j[0][l] = f[1][l] - f[2][l] + f[7][l] - f[8][l] + f[9][l] - f[10][l] + f[11][l] - f[12][l] +
                     f[13][l] - f[14][l];
        st.j[1][l] = f[3][l] - f[4][l] + f[7][l] - f[8][l] - f[9][l] + f[10][l] + f[15][l] - f[16][l] +
                     f[17][l] - f[18][l];
        st.j[2][l] = f[5][l] - f[6][l] + f[11][l] - f[12][l] - f[13][l] + f[14][l] + f[15][l] - f[16][l] -
                     f[17][l] + f[18][l];
        rho[l] = T(1) + st.drho[l];
        bad += ((rho[l] > lo) & (rho[l] < hi)) ? 0 : 1;  // no branch: the loop stays SIMD
        const T inv_rho = T(1) / rho[l];
        for (int k = 0; k < 3; ++k) u[k][l] = (Forced ? st.j[k][l] + T(0.5) * F[k][l] : st.j[k][l]) * inv_rho;
    }
    const T sp = T(1) - T(0.5) * om_p;
    const T sm = T(1) - T(0.5) * om_m;
    const T w0 = T(L::w[0]), w1 = T(L::w[1]), w2 = T(L::w[7]);
    // Per lane: the factors of fp and fm, K_0, and, premultiplied by the directions' weight,
    // the even part of the axis directions (A = w1 (K_1 + M_kk)), of the diagonal ones
    // (S = w2 (K_2 + M_aa + M_bb), D = w2 2 M_ab) and the odd part (V1 = w1 V, V2 = w2 V).
    T hp[W], hm[W], f0k[W], A[3][W], S[3][W], D[3][W], V1[3][W], V2[3][W];
    for (int l = 0; l < W; ++l) {
        const T B = st.B[l];
        const T ob = T(1) - B;
        const T a = ob * om_p;
        const T P2 = a - B;
        const T r = rho[l];
        const T usq15 = T(1.5) * (u[0][l] * u[0][l] + u[1][l] * u[1][l] + u[2][l] * u[2][l]);
        T K0 = P2 * (st.drho[l] - r * usq15) + (B * st.drho[l] + r * st.MS[l]);
        const T G9 = T(9) * ob * sp;
        if constexpr (Forced) K0 -= ob * sp * T(3) * (u[0][l] * F[0][l] + u[1][l] * F[1][l] + u[2][l] * F[2][l]);
        const T rR = r * st.R[l];
        const T K1 = K0 - rR;
        const T K2 = K1 - rR;
        hp[l] = T(0.5) * (T(1) - a);
        hm[l] = T(0.5) * (T(1) - ob * om_m - T(2) * B);
        f0k[l] = w0 * K0;
        const T q = T(4.5) * P2 * r;
        const T* const Td[3] = {st.Txx, st.Tyy, st.Tzz};
        T Mkk[3];
        for (int k = 0; k < 3; ++k) {
            Mkk[k] = q * u[k][l] * u[k][l] + r * Td[k][l];
            if constexpr (Forced) Mkk[k] += G9 * u[k][l] * F[k][l];
            A[k][l] = w1 * (K1 + Mkk[k]);
        }
        // pairs (x, y), (x, z), (y, z): index 0, 1, 2
        const int pa[3] = {0, 0, 1}, pb[3] = {1, 2, 2};
        const T* const To[3] = {st.Txy, st.Txz, st.Tyz};
        for (int p = 0; p < 3; ++p) {
            const int i = pa[p], k = pb[p];
            T m2 = T(2) * (q * u[i][l] * u[k][l] + r * To[p][l]);
            if constexpr (Forced) m2 += G9 * (u[i][l] * F[k][l] + u[k][l] * F[i][l]);
            S[p][l] = w2 * (K2 + Mkk[i] + Mkk[k]);
            D[p][l] = w2 * m2;
        }
        const T vm = T(3) * r * (ob * om_m + B);
        for (int k = 0; k < 3; ++k) {
            T v = vm * u[k][l] + r * st.L[k][l];
            if constexpr (Forced) v += T(3) * ob * sm * F[k][l];
            V1[k][l] = w1 * v;
            V2[k][l] = w2 * v;
        }
    }
    for (int l = 0; l < W; ++l) f[0][l] = T(2) * hp[l] * f[0][l] + f0k[l];
#pragma GCC unroll 9
    for (int k = 1; k <= 9; ++k) {
        const int i = 2 * k - 1;
        const int o = 2 * k;
        const int cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
        const bool diag = cx * cx + cy * cy + cz * cz == 2;
        // the plane of a diagonal direction and the sign of its cross term, or the axis
        const int p = !cz ? 0 : (!cy ? 1 : 2);
        const int ax = cx ? 0 : (cy ? 1 : 2);
        const bool same = diag && (p == 0 ? cx == cy : (p == 1 ? cx == cz : cy == cz));
        for (int l = 0; l < W; ++l) {
            const T even = diag ? (same ? S[p][l] + D[p][l] : S[p][l] - D[p][l]) : A[ax][l];
            const T odd = diag ? cdot(cx, cy, cz, V2[0][l], V2[1][l], V2[2][l])
                               : cdot(cx, cy, cz, V1[0][l], V1[1][l], V1[2][l]);
            const T ps = hp[l] * (f[i][l] + f[o][l]) + even;
            const T ms = hm[l] * (f[i][l] - f[o][l]) + odd;
            f[i][l] = ps + ms;
            f[o][l] = ps - ms;
        }
    }
    return bad;
}

template <class T>
class LatticeImpl final : public LatticeBase {
public:
    explicit LatticeImpl(const LatticeConfig& cfg) : cfg_(cfg) {
        validate(cfg_);
        nx_ = cfg_.shape[0];
        ny_ = cfg_.shape[1];
        nz_ = cfg_.shape[2];
        n_ = static_cast<long>(nx_) * ny_ * nz_;
        try {
            stride_ = padded_stride(n_);
            a_.assign(static_cast<size_t>(Q) * stride_, T(0));
            b_.assign(static_cast<size_t>(Q) * stride_, T(0));
            flags_.assign(static_cast<size_t>(n_), 0);
            // Streaming stores only pay when the arrays do not stay in the caches between
            // sweeps; a small lattice keeps its populations cached and is written normally.
            stream_ = cfg_.streaming_stores == 1 ||
                      (cfg_.streaming_stores == -1 &&
                       double(2 * Q) * double(stride_) * sizeof(T) > double(last_level_cache_bytes()));
        } catch (const std::bad_alloc&) {
            throw ConfigError("shape = (" + std::to_string(nx_) + ", " + std::to_string(ny_) +
                              ", " + std::to_string(nz_) + ") needs " +
                              fmt(2.0 * Q * sizeof(T) * double(n_) / 1e9) +
                              " GB of populations, more than this machine can allocate");
        }
        update_rates();
        // wall faces bounce their links back by the link masks (classify_cell)
        for (int k = 0; k < 3; ++k)
            if (cfg_.boundary[k] == Boundary::Wall) link_masks();
        classify();
        initialize({}, {});
    }

    const LatticeConfig& config() const override { return cfg_; }
    Precision precision() const override {
        return sizeof(T) == sizeof(double) ? Precision::Double : Precision::Float;
    }

    void set_solid(const std::vector<std::uint8_t>& mask) override {
        if (static_cast<long>(mask.size()) != n_)
            throw ConfigError("solid mask has " + std::to_string(mask.size()) +
                              " entries; the lattice has " + std::to_string(n_) + " cells");
        if (!coupled_.empty() || !interior_.empty())
            throw ConfigError("set_solid: the solid mask must be set before particles are added "
                              "(call set_particles with no particles first)");
        std::vector<long> opened;  // solid cells that become fluid
        for (long c = 0; c < n_; ++c) {
            if ((flags_[c] & kSolid) && !mask[c]) opened.push_back(c);
            flags_[c] = mask[c] ? kSolid : 0;
        }
        if (std::any_of(mask.begin(), mask.end(), [](std::uint8_t m) { return m != 0; })) link_masks();
        classify();
        sync_closed();
        for (long c : opened) {
            double m[4];
            stored_moments(c, m);
            const double u[3] = {0.0, 0.0, 0.0};
            set_equilibrium(c, 1.0 + m[0], u);
        }
    }
    std::vector<std::uint8_t> solid() const override {
        std::vector<std::uint8_t> m(static_cast<size_t>(n_));
        for (long c = 0; c < n_; ++c) m[c] = (flags_[c] & kSolid) ? 1 : 0;
        return m;
    }
    void set_body_force(const std::array<double, 3>& force) override {
        LatticeConfig c = cfg_;
        c.body_force = force;
        validate(c);
        cfg_ = c;
    }
    void set_pressure(double rho_low, double rho_high) override {
        LatticeConfig c = cfg_;
        c.rho_low = rho_low;
        c.rho_high = rho_high;
        validate(c);
        cfg_ = c;
    }

    void initialize(const std::vector<double>& rho, const std::vector<double>& u) override {
        if (!rho.empty() && static_cast<long>(rho.size()) != n_)
            throw ConfigError("initial density has " + std::to_string(rho.size()) +
                              " values; expected one per cell (" + std::to_string(n_) + ")");
        if (!u.empty() && static_cast<long>(u.size()) != 3 * n_)
            throw ConfigError("initial velocity has " + std::to_string(u.size()) +
                              " values; expected three per cell (" + std::to_string(3 * n_) + ")");
        // Validate everything before writing anything, so a refused call changes nothing.
        for (long c = 0; c < n_; ++c) {
            const double r = rho.empty() ? 1.0 : rho[c];
            const double vx = u.empty() ? 0.0 : u[3 * c];
            const double vy = u.empty() ? 0.0 : u[3 * c + 1];
            const double vz = u.empty() ? 0.0 : u[3 * c + 2];
            if (!std::isfinite(r) || r <= cfg_.rho_min || r >= cfg_.rho_max ||
                !std::isfinite(vx) || !std::isfinite(vy) || !std::isfinite(vz))
                throw ConfigError("initial state at cell " + cell_name(c) + ": rho = " + fmt(r) +
                                  ", u = (" + fmt(vx) + ", " + fmt(vy) + ", " + fmt(vz) +
                                  "); rho must be finite in (" + fmt(cfg_.rho_min) + ", " +
                                  fmt(cfg_.rho_max) + ") and u finite");
        }
        for (long c = 0; c < n_; ++c) {
            const double r = rho.empty() ? 1.0 : rho[c];
            const double vx = u.empty() ? 0.0 : u[3 * c];
            const double vy = u.empty() ? 0.0 : u[3 * c + 1];
            const double vz = u.empty() ? 0.0 : u[3 * c + 2];
            const double usq = vx * vx + vy * vy + vz * vz;
            for (int i = 0; i < Q; ++i) {
                const double cu = L::c[i][0] * vx + L::c[i][1] * vy + L::c[i][2] * vz;
                a_[at(i, c)] = static_cast<T>(
                    L::w[i] * ((r - 1.0) + r * (3.0 * cu + 4.5 * cu * cu - 1.5 * usq)));
            }
        }
        sync_closed();
        steps_ = 0;
    }

    // A closed cell is not updated; all it keeps is its density, for when it opens again (see
    // set_particles), as the state f~_0 = rho - 1, f~_i = 0 for i > 0, in both population
    // arrays: the sweep can then write a SIMD block with closed lanes whole (keep_closed)
    // or leave the cell alone. These put a closed cell's state in that form (its density
    // unchanged; a second call changes nothing): all closed cells, after the state is set,
    // and the cells that have just closed.
    void sync_closed() {
#pragma omp parallel for schedule(static)
        for (long c = 0; c < n_; ++c)
            if (flags_[c] & kClosed) sync_cell(c);
    }
    void sync_cell(long c) {
        double drho = 0.0;
        for (int i = 0; i < Q; ++i) drho += double(a_[at(i, c)]);
        for (int i = 0; i < Q; ++i) a_[at(i, c)] = b_[at(i, c)] = i == 0 ? T(drho) : T(0);
    }

    void step(int n) override {
        if (n < 0) throw ConfigError("step count n = " + std::to_string(n) + " must be >= 0");
        const bool forced =
            cfg_.body_force[0] != 0.0 || cfg_.body_force[1] != 0.0 || cfg_.body_force[2] != 0.0;
        for (int s = 0; s < n; ++s) {
            const long bad = forced ? sweep<true>() : sweep<false>();
            if (bad) report_instability(first_bad_cell(), bad);
            a_.swap(b_);
            ++steps_;
            if (!coupled_.empty()) reduce_particle_forces();
        }
    }
    long steps_done() const override { return steps_; }

    // Moments of the state after the last step: the stored post-collision populations have the
    // density and momentum of the cell's last collision input, rho = 1 + sum f~*, and
    // rho u = sum c f~* - F/2 (Guo forcing adds F to the momentum in the collision).
    void macroscopic(std::vector<double>& rho, std::vector<double>& u) const override {
        rho.assign(static_cast<size_t>(n_), 1.0);
        u.assign(static_cast<size_t>(3 * n_), 0.0);
#pragma omp parallel for schedule(static)
        for (long c = 0; c < n_; ++c) {
            if (flags_[c] & kClosed) continue;
            double m[4];
            stored_moments(c, m);
            rho[c] = 1.0 + m[0];
            for (int k = 0; k < 3; ++k) u[3 * c + k] = m[1 + k];
        }
    }

    Diagnostics diagnostics() const override {
        Diagnostics d;
        double dmass = 0, px = 0, py = 0, pz = 0, umax2 = 0;
        long fluid = 0;
#pragma omp parallel for schedule(static) reduction(+ : dmass, px, py, pz, fluid) \
    reduction(max : umax2)
        for (long c = 0; c < n_; ++c) {
            if (flags_[c] & kClosed) continue;
            double m[4];
            stored_moments(c, m);
            const double rho = 1.0 + m[0];
            dmass += m[0];
            px += rho * m[1];
            py += rho * m[2];
            pz += rho * m[3];
            umax2 = std::max(umax2, m[1] * m[1] + m[2] * m[2] + m[3] * m[3]);
            ++fluid;
        }
        d.mass = double(fluid) + dmass;
        d.momentum = {px, py, pz};
        d.max_speed = std::sqrt(umax2);
        d.max_mach = d.max_speed / std::sqrt(L::cs2);
        d.fluid_cells = fluid;
        return d;
    }

    std::vector<double> populations() const override {
        std::vector<double> f(static_cast<size_t>(Q) * n_);
        for (int i = 0; i < Q; ++i)
            for (long c = 0; c < n_; ++c) f[i * n_ + c] = double(a_[at(i, c)]) + L::w[i];
        return f;
    }
    void set_populations(const std::vector<double>& f) override {
        if (f.size() != static_cast<size_t>(Q) * n_)
            throw ConfigError("populations have " + std::to_string(f.size()) +
                              " values; expected 19 per cell (" + std::to_string(Q * n_) + ")");
        for (size_t k = 0; k < f.size(); ++k)
            if (!std::isfinite(f[k]))
                throw ConfigError("populations contain a non-finite value at index " +
                                  std::to_string(k));
        for (int i = 0; i < Q; ++i)
            for (long c = 0; c < n_; ++c) a_[at(i, c)] = static_cast<T>(f[i * n_ + c] - L::w[i]);
        sync_closed();
    }

    std::vector<double> state() const override {
        std::vector<double> s(static_cast<size_t>(Q) * n_);
        for (int i = 0; i < Q; ++i)
            for (long c = 0; c < n_; ++c) s[i * n_ + c] = double(a_[at(i, c)]);
        return s;
    }
    void set_state(const std::vector<double>& s) override {
        if (s.size() != static_cast<size_t>(Q) * n_)
            throw ConfigError("state has " + std::to_string(s.size()) + " values; expected 19 per cell (" +
                              std::to_string(Q * n_) + ")");
        for (size_t k = 0; k < s.size(); ++k)
            if (!std::isfinite(s[k]) || double(static_cast<T>(s[k])) != s[k])
                throw ConfigError("state value at index " + std::to_string(k) +
                                  " is not finite or not representable in the lattice's precision");
        for (int i = 0; i < Q; ++i)
            for (long c = 0; c < n_; ++c) a_[at(i, c)] = static_cast<T>(s[i * n_ + c]);
        sync_closed();
    }

    double bytes_per_cell_update() const override { return 2.0 * Q * sizeof(T) + 1.0; }

    // Places the spheres (lattice units) and rebuilds the coupled-cell table (paper Eqs. 8-10).
    void set_particles(const ParticleSet& p) override {
        if (p.size() > 0 && (p.radius.size() != p.pos.size() / 3))
            throw ConfigError("particles: pos must have 3 values per radius");
        const std::array<bool, 3> periodic{cfg_.boundary[0] == Boundary::Periodic,
                                           cfg_.boundary[1] == Boundary::Periodic,
                                           cfg_.boundary[2] == Boundary::Periodic};
        if (slot_.empty()) slot_.assign(static_cast<size_t>(n_), -1);
        // Undo the previous table; remember which cells were skipped interior cells.
        for (const auto& c : coupled_) {
            slot_[c.cell] = -1;
            flags_[c.cell] &= std::uint8_t(~(kCoupled | kInterior));
        }
        std::vector<long> was_interior;
        was_interior.swap(interior_);
        for (long c : was_interior) flags_[c] &= std::uint8_t(~(kCoupled | kInterior));

        CouplingStats st;
        try {
            build_coupled_cells(cfg_.shape, periodic, p, cfg_.weighting, cfg_.tau, slot_,
                                coupled_, shares_, work_, st);
        } catch (...) {  // refused input: leave the lattice without spheres, consistently
            for (const auto& c : coupled_) slot_[c.cell] = -1;
            coupled_.clear();
            particles_ = ParticleSet{};
            forces_.clear();
            torques_.clear();
            stats_ = CouplingStats{};
            throw;
        }
        const auto t0 = std::chrono::steady_clock::now();
        for (const auto& cc : coupled_) {
            if (flags_[cc.cell] & kSolid) {  // a flagged solid cell stays solid
                slot_[cc.cell] = -1;
                continue;
            }
            flags_[cc.cell] |= kCoupled;
        }
        // Interior cells: fully covered, with all 18 neighbours fully covered. Their fluid never
        // reaches the outside (links from them bounce back at fully covered cells), so they are
        // not updated; the spheres' force comes from the cells that are.
        // Spheres that reach within 1.5 cells of a wall or pressure face keep their interior:
        // the fully covered cells between such an interior and the face would have no fluid
        // neighbour to refill the mass that the moving-wall bounce-back moves (measured: a
        // coarse grain pushed by a servo wall drained them until the lattice went unstable).
        std::vector<std::uint8_t> keeps_interior(static_cast<size_t>(p.size()), 1);
        for (long q = 0; q < p.size(); ++q)
            for (int k = 0; k < 3; ++k) {
                if (cfg_.boundary[k] == Boundary::Periodic) continue;
                const double x = p.pos[3 * q + k], r = p.radius[q] + 1.5;
                if (x - r < 0.0 || x + r > double(cfg_.shape[k])) keeps_interior[q] = 0;
            }
        if (cfg_.skip_interior_cells) {
            const std::array<int, 3> n{nx_, ny_, nz_};
            // per thread, in cell order: the threads' parts follow each other (static schedule)
            std::vector<std::vector<long>> found(static_cast<size_t>(omp_get_max_threads()));
            const long nc = static_cast<long>(coupled_.size());
#pragma omp parallel
            {
                std::vector<long>& mine = found[static_cast<size_t>(omp_get_thread_num())];
#pragma omp for schedule(static)
                for (long s = 0; s < nc; ++s) {
                    const CoupledCell& cc = coupled_[s];
                    if (cc.eps < 1.0 || (flags_[cc.cell] & kSolid)) continue;
                    bool skippable = true;
                    for (int q = 0; q < cc.count; ++q) skippable = skippable && keeps_interior[shares_[cc.first + q].pid];
                    if (!skippable) continue;
                    const long c = cc.cell;
                    const int pos[3] = {int(c % nx_), int((c / nx_) % ny_), int(c / (long(nx_) * ny_))};
                    bool inner = true;
                    for (int i = 1; i < Q && inner; ++i) {
                        int q[3];
                        for (int k = 0; k < 3; ++k) {
                            q[k] = pos[k] + L::c[i][k];
                            if (q[k] < 0 || q[k] >= n[k]) {
                                if (cfg_.boundary[k] != Boundary::Periodic) inner = false;
                                q[k] = (q[k] + n[k]) % n[k];
                            }
                        }
                        if (!inner) break;
                        const int sl = slot_[idx(q[0], q[1], q[2])];
                        inner = sl >= 0 && coupled_[sl].eps >= 1.0;
                    }
                    if (inner) mine.push_back(c);
                }
            }
            for (const auto& v : found) interior_.insert(interior_.end(), v.begin(), v.end());
            if (!std::is_sorted(interior_.begin(), interior_.end())) std::sort(interior_.begin(), interior_.end());
            for (long c : interior_) flags_[c] |= kInterior;
        }
        // A cell that stops being an interior cell restarts from equilibrium at its stored
        // density and the solid velocity (or rest, if no sphere covers it any more).
#pragma omp parallel for schedule(static)
        for (long w = 0; w < static_cast<long>(was_interior.size()); ++w) {
            const long c = was_interior[w];
            if (flags_[c] & kInterior) continue;
            double m[4];
            stored_moments(c, m);
            double u[3] = {0.0, 0.0, 0.0};
            if (slot_[c] >= 0)
                for (int k = 0; k < 3; ++k) u[k] = shares_[coupled_[slot_[c]].first].us[k];
            set_equilibrium(c, 1.0 + m[0], u);
        }
        // Only a cell whose interior status changed, and its neighbours, can change their link
        // rules (kSlow depends on closed neighbours only).
        // (Both lists are sorted.) Where that is many cells, all cells are classified again,
        // in parallel.
        std::vector<long> changed;
        std::set_symmetric_difference(was_interior.begin(), was_interior.end(), interior_.begin(),
                                      interior_.end(), std::back_inserter(changed));
#pragma omp parallel for schedule(static)
        for (long w = 0; w < static_cast<long>(changed.size()); ++w)
            if (flags_[changed[w]] & kInterior) sync_cell(changed[w]);  // it has just closed
        if (!interior_.empty()) link_masks();
        if (long(changed.size()) * (Q + 1) > n_ / 4) {
            changed.clear();
            classify();
        }
        for (long c : changed) {
            classify_cell(c);
            const int pos[3] = {int(c % nx_), int((c / nx_) % ny_), int(c / (long(nx_) * ny_))};
            for (int i = 1; i < Q; ++i) {
                int q[3];
                bool ok = true;
                for (int k = 0; k < 3; ++k) {
                    const int nk = cfg_.shape[k];
                    q[k] = pos[k] + L::c[i][k];
                    if (q[k] < 0 || q[k] >= nk) {
                        if (cfg_.boundary[k] != Boundary::Periodic) ok = false;
                        q[k] = (q[k] + nk) % nk;
                    }
                }
                if (ok) classify_cell(idx(q[0], q[1], q[2]));
            }
        }
        particles_ = p;
        rank_spheres(periodic);
        solid_sums();
        forces_.assign(static_cast<size_t>(3 * p.size()), 0.0);
        torques_.assign(static_cast<size_t>(3 * p.size()), 0.0);
        st.interior_cells = static_cast<long>(interior_.size());
        st.update_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        stats_ = st;
    }

    const std::vector<double>& particle_forces() const override { return forces_; }
    const std::vector<double>& particle_torques() const override { return torques_; }
    CouplingStats coupling_stats() const override { return stats_; }

    std::vector<double> solid_fraction() const override {
        std::vector<double> e(static_cast<size_t>(n_), 0.0);
        for (long c = 0; c < n_; ++c)
            if (flags_[c] & kSolid) e[c] = 1.0;
        for (const auto& cc : coupled_)
            if (!(flags_[cc.cell] & kSolid)) e[cc.cell] = cc.eps;
        return e;
    }

private:
    // Cells per SIMD block of the interior sweep: one 64-byte vector.
    static constexpr int kLanes = 64 / int(sizeof(T));
    // The SIMD sweep asks for each source stream's line this many blocks ahead: with 19 streams
    // read and 19 written, the hardware prefetchers alone leave the core waiting on the loads
    // (faster with it in side-by-side runs during development; 2 to 16 lines did about as well).
    static constexpr int kPrefetchLines = 4;
    // Likewise for the records of solid sums of coupled blocks (sweep): 2 blocks ahead, 1.2-1.3x
    // the packing rate in float in side-by-side runs during development (1 to 4 did about as well).
    static constexpr int kRecordPrefetchBlocks = 2;
    static constexpr int kClosedPrefetchBlocks = 2;  // see the sweep

    // The flags of the kLanes cells from c0 (a multiple of kLanes), or-ed.
    inline std::uint8_t any_flag(long c0) const {
        std::uint8_t any = 0;
        for (int l = 0; l < kLanes; ++l) any |= flags_[c0 + l];
        return any;
    }
    // Whether the block of cells from c0, which spans the end of a row and the start of the
    // next, is swept as one SIMD block (sweep): its rows are at least a block long, so that it
    // holds two rows only, and none of its cells needs the per-cell link rules.
    // (the block's flags are read only for rows of at least a block: a shorter row's block can
    // reach past the last cell)
    inline bool junction_block(long c0) const { return nx_ >= kLanes && junction_flags(any_flag(c0)); }
    static bool junction_flags(std::uint8_t any) { return !(any & kFace); }

    // Bits a..b-1 set (empty if b <= a).
    static unsigned lane_mask(int a, int b) {
        return b <= a ? 0u : (((1u << (b - a)) - 1u) << a);
    }

    // Cell index of (x, y, z), x fastest (LatticeBase::index without the virtual call).
    inline long idx(int x, int y, int z) const { return x + long(nx_) * (y + long(ny_) * z); }

    // Offset of cell c's first field in a per-block record array of `fields` fields (solid_,
    // moments_; see solid_sums); its field q is kLanes further per q. c must be in a block
    // that holds a coupled cell.
    inline long record_offset(long c, int fields) const {
        return (long(block_slot_[c / kLanes]) * fields) * kLanes + c % kLanes;
    }
    inline float* solid_record(long c) { return solid_.data() + record_offset(c, kSolidFields); }
    // Whether cell c can have links from skipped interior cells, whose moving-wall momentum the
    // force reduction books (a wall record and entry, see solid_sums): per the link masks, or
    // always for a cell with a pressure-face link (kFace: general rules, no masks kept).
    inline bool has_interior_links(long c) const {
        return (flags_[c] & kFace) || (!interior_links_.empty() && interior_links_[c] != 0);
    }

    // Offset of cell c's first field in wall_ and wall_us_ (3 fields, kLanes apart), for a
    // coupled cell with links from skipped interior cells (has_interior_links); see solid_sums.
    inline long wall_offset(long c) const { return (long(wall_slot_[c / kLanes]) * 3) * kLanes + c % kLanes; }

    // The one place that knows the memory layout: structure of arrays, direction-major.
    inline long at(int i, long c) const { return i * stride_ + c; }

    // Each direction's array starts 320 bytes past a multiple of 4 KiB from the previous one, so
    // that the 19 + 19 streams of a sweep do not compete for the same cache sets (with an
    // unpadded power-of-two-like cell count they all alias and the sweep runs at half speed).
    static long padded_stride(long n) {
        const long page = 4096 / long(sizeof(T)), shift = 320 / long(sizeof(T));
        return ((n + page - 1) / page) * page + shift;
    }

    std::string cell_name(long c) const {
        const long x = c % nx_, y = (c / nx_) % ny_, z = c / (static_cast<long>(nx_) * ny_);
        return "(" + std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(z) + ")";
    }

    void update_rates() {
        om_p_ = T(1.0 / cfg_.tau);
        if (cfg_.collision == Collision::TRT) {
            const double tau_m = 0.5 + cfg_.magic / (cfg_.tau - 0.5);
            om_m_ = T(1.0 / tau_m);
        } else {
            om_m_ = om_p_;
        }
    }

    // Marks the cells that need the general link rules (a link that leaves the domain through a
    // wall or pressure face, or comes from a solid or skipped interior cell) and the cells whose
    // links only wrap around a periodic x axis. Blocks of cells without any flag are swept by
    // the SIMD loop. Periodic wrap-around along y and z is taken care of by the per-row source
    // offsets, so it needs no rule of its own.
    void classify_cell(long c) {
        const std::array<int, 3> n{nx_, ny_, nz_};
        const int x = int(c % nx_), y = int((c / nx_) % ny_), z = int(c / (long(nx_) * ny_));
        flags_[c] &= std::uint8_t(kSolid | kCoupled | kInterior);
        bool face = cfg_.general_links_only, closed = false, wrapx = false;
        std::uint32_t bounce = 0, inner = 0;
        for (int i = 1; i < Q && !face; ++i) {
            std::array<int, 3> s{x - L::c[i][0], y - L::c[i][1], z - L::c[i][2]};
            bool wall = false, pressure = false;
            for (int k = 0; k < 3; ++k) {
                if (s[k] >= 0 && s[k] < n[k]) continue;
                if (cfg_.boundary[k] == Boundary::Wall) wall = true;
                if (cfg_.boundary[k] == Boundary::Pressure) pressure = true;
                if (k == 0 && cfg_.boundary[k] == Boundary::Periodic) wrapx = true;
                s[k] = (s[k] + n[k]) % n[k];
            }
            // A link through a wall face is bounced back (also when it crosses a pressure face
            // too), like a link from a closed cell: the SIMD blocks take it from the masks.
            // A link through a pressure face only needs the general rules (kFace).
            if (wall) {
                closed = true;
                bounce |= 1u << i;
                continue;
            }
            face = face || pressure;
            const std::uint8_t fs = face ? 0 : flags_[idx(s[0], s[1], s[2])];
            if (fs & kClosed) {
                closed = true;
                bounce |= 1u << i;
                if (fs & kInterior) inner |= 1u << i;
            }
        }
        // the links of a SIMD block's cell with closed neighbours (see closed_links)
        if (!bounce_links_.empty()) {
            bounce_links_[c] = face ? 0u : bounce;
            interior_links_[c] = face ? 0u : inner;
        }
        // (a cell with closed neighbours whose links also wrap around x keeps kWrapX: the SIMD
        // gather then wraps its upstream x before the closed links are set)
        if (face)
            flags_[c] |= kSlow | kFace;
        else if (closed)
            flags_[c] |= wrapx ? kSlow | kWrapX : kSlow;
        else if (wrapx)
            flags_[c] |= kWrapX;
    }

    // The link masks are made once a lattice has closed cells (all cells' masks are zero
    // then, and the cells next to closed ones are classified next), one SIMD block longer
    // than the lattice so that a block's lanes can be read whole.
    void link_masks() {
        if (!bounce_links_.empty()) return;
        bounce_links_.assign(static_cast<size_t>(n_ + kLanes), 0u);
        interior_links_.assign(static_cast<size_t>(n_ + kLanes), 0u);
    }

    void classify() {
#pragma omp parallel for schedule(static)
        for (long c = 0; c < n_; ++c) classify_cell(c);
    }

    // Offsets such that src[srow[i] + x] is the upstream population f_i of cell (x, y, z) for a
    // cell on the fast path (y and z wrapped on periodic axes, clamped otherwise: the clamped
    // entries are never used because such cells take the general path).
    void row_sources(int y, int z, long (&srow)[Q]) const {
        for (int i = 0; i < Q; ++i) {
            int ys = y - L::c[i][1], zs = z - L::c[i][2];
            ys = ys < 0 ? ys + ny_ : (ys >= ny_ ? ys - ny_ : ys);
            zs = zs < 0 ? zs + nz_ : (zs >= nz_ ? zs - nz_ : zs);
            srow[i] = at(i, idx(0, ys, zs)) - L::c[i][0];
        }
    }

    // Pulls the 19 incoming populations of cell c = (x, y, z) from src, applying the link rules.
    // Links bounced back from skipped interior cells are marked in *interior_links (bit i).
    inline void gather(const T* src, int x, int y, int z, long c, const long (&srow)[Q],
                       T (&fl)[Q][1], std::uint32_t* interior_links = nullptr) const {
        T* f = &fl[0][0] - 0;  // one lane: f[i] is fl[i][0]
        static_assert(sizeof(fl) == Q * sizeof(T), "one lane per population");
        if (!(flags_[c] & (kSlow | kWrapX))) {
#pragma GCC unroll 19
            for (int i = 0; i < Q; ++i) f[i] = src[srow[i] + x];
            return;
        }
        if (!(flags_[c] & kFace)) {
            // the upstream x wraps around (kWrapX) and/or the upstream cell is closed or beyond a
            // wall face: bit i of bounce_links_ (kSlow without kFace; the masks exist whenever a
            // lattice has closed cells or walls, see classify_cell)
            f[0] = src[c];
            const std::uint32_t bounced = bounce_links_.empty() ? 0u : bounce_links_[c];
            if (interior_links && bounced) *interior_links |= interior_links_[c];
#pragma GCC unroll 18
            for (int i = 1; i < Q; ++i) {
                if ((bounced >> i) & 1u) {
                    f[i] = src[at(L::opp(i), c)];  // half-way bounce-back
                    continue;
                }
                const int cx = L::c[i][0];
                int xs = x - cx;
                xs = xs < 0 ? xs + nx_ : (xs >= nx_ ? xs - nx_ : xs);
                f[i] = src[srow[i] + cx + xs];
            }
            return;
        }
        f[0] = src[c];
        const std::array<int, 3> pos{x, y, z};
        const std::array<int, 3> n{nx_, ny_, nz_};
        const T rho_w_face[2] = {T(cfg_.rho_low), T(cfg_.rho_high)};
        for (int i = 1; i < Q; ++i) {
            std::array<int, 3> s{};
            bool wall = false;
            int pface = -1, pface_axis = 0;
            for (int k = 0; k < 3; ++k) {
                s[k] = pos[k] - L::c[i][k];
                if (s[k] < 0 || s[k] >= n[k]) {
                    const Boundary b = cfg_.boundary[k];
                    if (b == Boundary::Periodic) {
                        s[k] = (s[k] + n[k]) % n[k];
                    } else if (b == Boundary::Wall) {
                        wall = true;
                    } else {
                        pface = s[k] < 0 ? 0 : 1;
                        pface_axis = k;
                    }
                }
            }
            const int o = L::opp(i);
            if (!wall && pface < 0) {
                const long sc = idx(s[0], s[1], s[2]);
                if (!(flags_[sc] & kClosed)) {
                    f[i] = src[at(i, sc)];
                    continue;
                }
                if (interior_links && (flags_[sc] & kInterior)) *interior_links |= 1u << i;
                wall = true;
            }
            if (wall) {
                f[i] = src[at(o, c)];  // half-way bounce-back
                continue;
            }
            // Pressure face: the upstream cell is a ghost one cell outside, extrapolated from the
            // boundary cell m next to it along the flow axis (non-equilibrium extrapolation, Guo,
            // Zheng & Shi 2002): f_g = f*(m) + feq(rho_g, u_m) - feq(rho_m, u_m), with the ghost
            // density rho_g = 2 rho_w - rho_m so that rho_w holds at the half-way face.
            s[pface_axis] = pface == 0 ? 0 : n[pface_axis] - 1;
            const long m = idx(s[0], s[1], s[2]);
            if (flags_[m] & kClosed) {
                f[i] = src[at(o, c)];  // the ghost behind a solid cell is solid
                continue;
            }
            T drho = 0, j[3] = {0, 0, 0};
            for (int q = 0; q < Q; ++q) {
                const T v = src[at(q, m)];
                drho += v;
                for (int k = 0; k < 3; ++k) j[k] += T(L::c[q][k]) * v;
            }
            const T rho_m = T(1) + drho;
            T um[3];
            for (int k = 0; k < 3; ++k) um[k] = (j[k] - T(0.5) * T(cfg_.body_force[k])) / rho_m;
            const T cu = T(L::c[i][0]) * um[0] + T(L::c[i][1]) * um[1] + T(L::c[i][2]) * um[2];
            const T usq = um[0] * um[0] + um[1] * um[1] + um[2] * um[2];
            const T rw = rho_w_face[pface];
            f[i] = src[at(i, m)] + T(2) * (rw - rho_m) * T(L::w[i]) *
                                         (T(1) + T(3) * cu + T(4.5) * cu * cu - T(1.5) * usq);
        }
    }

    void set_equilibrium(long c, double r, const double (&u)[3]) {
        const double usq = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        for (int i = 0; i < Q; ++i) {
            const double cu = L::c[i][0] * u[0] + L::c[i][1] * u[1] + L::c[i][2] * u[2];
            a_[at(i, c)] =
                static_cast<T>(L::w[i] * ((r - 1.0) + r * (3.0 * cu + 4.5 * cu * cu - 1.5 * usq)));
        }
    }

    // Links bounced back from skipped interior cells (bit i of `inner`) get the moving-wall
    // term of the sphere's velocity at the half-way point, f_i += 2 w_i rho0 (c_i . u_w) / cs^2;
    // the momentum the fluid takes from that wall, (f_i + f*_opp(i)) c_i, is returned in dP so
    // that it is booked on the sphere and momentum is conserved. At the half-way point
    // x - c_i / 2, u_w = u_s - omega x c_i / 2 with u_s at the cell centre, and c_i . (omega x c_i)
    // = 0, so c_i . u_w = c_i . u_s: only the first sphere's u_s enters, field q at us[q kLanes]
    // (wall_us_, see solid_sums).
    void interior_wall_links(T (&f)[Q][1], std::uint32_t inner, const float* us,
                             T (&dP)[3][1]) const {
        unsigned lanes[Q];
        for (int i = 0; i < Q; ++i) lanes[i] = (inner >> i) & 1u;
        moving_wall<1>(f, lanes, us, dP);
    }
    // The same for W lanes (the SIMD blocks' closed_links): lane l of direction i takes the
    // term where bit l of lanes[i] is set; us[q kLanes + l] is lane l's u_s.
    template <int W>
    static void moving_wall(T (&f)[Q][W], const unsigned (&lanes)[Q], const float* us, T (&dP)[3][W]) {
        for (int k = 0; k < 3; ++k)
            for (int l = 0; l < W; ++l) dP[k][l] = T(0);
#pragma GCC unroll 18
        for (int i = 1; i < Q; ++i) {
            if (!lanes[i]) continue;
            const int cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
            const T w6 = T(6.0 * L::w[i]), w2 = T(2.0 * L::w[i]);
            for (int l = 0; l < W; ++l) {
                const T cu = cdot(cx, cy, cz, T(us[l]), T(us[kLanes + l]), T(us[2 * kLanes + l]));
                const T f_bb = f[i][l];
                const T fw = f_bb + w6 * cu;
                const bool on = (lanes[i] >> l) & 1u;
                f[i][l] = on ? fw : f_bb;
                const T add = on ? fw + f_bb + w2 : T(0);  // unshifted f_i + f*_opp
                if (cx) dP[0][l] += cx > 0 ? add : -add;
                if (cy) dP[1][l] += cy > 0 ? add : -add;
                if (cz) dP[2][l] += cz > 0 ? add : -add;
            }
        }
    }

    // Partially saturated cells (paper Eq. 8 with Eq. 9 and Eq. 10), for a block of W cells:
    //   f_i* = f_i + (1 - B) Omega^f_i + sum_s B_s Omega^s_i,
    //   Omega^s_i = f_opp(i) - f^eq_opp(i)(rho, u) + f^eq_i(rho, u_s) - f_i,
    // where Omega^f is the fluid collision (BGK or TRT, with the body force), B the total weight
    // and B_s each covering sphere's share of it. u_s is the sphere's velocity at the link
    // midpoint x + c_i/2 (Eq. 10) when link_velocity is set, at the cell centre otherwise.
    // The spheres enter through the per-cell sums of SolidTerm, computed once per geometry
    // update (solid_sums), the collision through collide_partial. What the spheres'
    // momentum needs of the fluid (rho and F/2 - j, see reduce_particle_forces) is kept per
    // coupled cell in moments_ (the caller keeps the moving-wall momentum dP_wall of the
    // interior links in wall_).
    // The records are stored by SIMD block (see solid_sums): rec[q * kLanes + l] is field q
    // of lane l, mom[q * kLanes + l] receives moment q of lane l, for lanes l0 <= l < l1 (the
    // lanes of a block outside the row belong to other rows and are not stored). W = kLanes
    // is a block, whose fields are then whole vectors; W = 1 is the per-cell collision of the
    // general path (rec and mom pointing at its lane), with the same arithmetic.
    template <bool Forced, int W>
    __attribute__((always_inline)) inline int collide_coupled(T (&f)[Q][W], const float* rec, T* mom, int l0, int l1, T om_p, T om_m,
                        const T (&F)[3][W], T lo, T hi) {
        SolidTerm<T, W> st;
        T* const fields[kSolidFields - 1] = {st.B, st.L[0], st.L[1], st.L[2], st.Txx, st.Tyy,
                                             st.Tzz, st.Txy, st.Txz, st.Tyz, st.R};
        for (int l = 0; l < W; ++l) fields[0][l] = T(rec[l]);
#pragma GCC unroll 11
        for (int q = 1; q < kSolidFields - 1; ++q)
            for (int l = 0; l < W; ++l) fields[q][l] = T(rec[(q + 1) * kLanes + l]);
        for (int l = 0; l < W; ++l)  // Mc - S, see SolidTerm
            st.MS[l] = st.R[l] - (st.Txx[l] + st.Tyy[l] + st.Tzz[l]) * T(1.0 / 3.0);
        // The body force acts on the fluid part of the cell only, scaled by (1 - eps) / (1 - B)
        // (field 1, see solid_sums); the solid part's share, V F on the sphere, is the caller's.
        T Fs[3][W];
        for (int k = 0; k < 3; ++k)
            for (int l = 0; l < W; ++l) Fs[k][l] = Forced ? F[k][l] * T(rec[kLanes + l]) : F[k][l];
        const int bad = collide_partial<T, Forced, W>(f, om_p, om_m, Fs, lo, hi, st);
        T m[kMomentFields][W];
        for (int l = 0; l < W; ++l) {
            for (int k = 0; k < 3; ++k) m[k][l] = (Forced ? T(0.5) * Fs[k][l] : T(0)) - st.j[k][l];
            m[3][l] = T(1) + st.drho[l];
        }
        if (W == kLanes && l0 == 0 && l1 == W && stream_moments_) {
            for (int q = 0; q < kMomentFields; ++q) stream_line(mom + q * kLanes, m[q]);
        } else if (l0 == 0 && l1 == W) {
            for (int q = 0; q < kMomentFields; ++q)
                for (int l = 0; l < W; ++l) mom[q * kLanes + l] = m[q][l];
        } else {
            for (int q = 0; q < kMomentFields; ++q)
                for (int l = l0; l < l1; ++l) mom[q * kLanes + l] = m[q][l];
        }
        return bad;
    }

    // The per-cell sums over the covering spheres that the solid term needs (SolidTerm), and
    // the force scale (1 - eps) / (1 - B), one record per coupled cell. The fluid collision
    // enters with weight (1 - B), so with the scale the cell's fluid receives (1 - eps) F
    // whatever the weighting (for NT the factor is ((1 - eps) + (tau - 1/2)) / (1 + (tau - 1/2));
    // 1 for linear weighting). Also the force reduction's entries (force_shares_).
    //
    // Records are kept per SIMD block of the sweep (kLanes cells from a multiple of kLanes) that
    // holds a coupled cell, numbered in cell order (block_slot_): block b's field q for lane l
    // is solid_[(b * kSolidFields + q) * kLanes + l], and its moments are laid out the same way
    // in moments_. A block's records are thus whole vectors, loaded without gathers; lanes
    // without spheres hold B = 0 and force scale 1 (the plain fluid collision).
    void solid_sums() {
        const long nc = static_cast<long>(coupled_.size());
        if (coupled_.size() > size_t(INT_MAX))
            throw ConfigError("particles: " + std::to_string(nc) + " coupled cells, more than the " +
                              std::to_string(INT_MAX) + " the force reduction can index");
        // The blocks holding a coupled cell, numbered in cell order, and the coupled cells of
        // each (cc_first[b] .. cc_first[b + 1] of coupled_, which is in cell order; flagged solid
        // cells in that range take no part).
        block_slot_.assign(static_cast<size_t>((n_ + kLanes - 1) / kLanes), -1);
        std::vector<long> cc_first, block_id;
        long nb = 0;
        for (long c = 0, k_at = -1, c_at = 0; c < nc; ++c) {
            const long k = coupled_[c].cell / kLanes;
            if (k != k_at) {
                k_at = k;
                c_at = c;
            }
            if ((flags_[coupled_[c].cell] & kCoupled) && block_slot_[k] < 0) {
                block_slot_[k] = int(nb++);
                cc_first.push_back(c_at);
                block_id.push_back(k);
            }
        }
        cc_first.push_back(nc);
        if (size_t(kMomentFields * kLanes) * size_t(nb) > size_t(INT_MAX))
            throw ConfigError("particles: " + std::to_string(nb) + " blocks of coupled cells, more than the " +
                              std::to_string(INT_MAX / (kMomentFields * kLanes)) + " the force reduction can index");
        // Each block's records are set below, lanes without spheres to B = 0 and force scale 1.
        // The moments and wall_ are written by the sweep before they are read: they only grow.
        solid_.resize(static_cast<size_t>(kSolidFields * kLanes * nb));
        const size_t n_mom = static_cast<size_t>(kMomentFields * kLanes * nb);
        if (moments_.size() < n_mom) moments_.resize(n_mom);
        // Like the populations, moments that do not stay in the caches until the force
        // reduction reads them are written with streaming stores.
        stream_moments_ = stream_ && double(n_mom * sizeof(T)) > 0.5 * double(last_level_cache_bytes());
        // The force reduction's entries: one per sphere of each updated coupled cell (skipped
        // interior cells and flagged solid cells take no part), in cell order; and one per
        // cell with links from skipped interior cells (has_interior_links), which give its
        // first sphere a moving-wall momentum. Counted per block, then placed.
        const auto updated = [&](const CoupledCell& cc) {
            return (flags_[cc.cell] & kCoupled) && !(flags_[cc.cell] & kClosed);
        };
        // Only links from skipped interior cells carry a moving wall: without such cells (interior
        // cells updated, the engine's default), the cells next to walls or flagged solids need
        // no wall entries.
        wall_links_ = !interior_.empty();
        std::vector<long> n_share(static_cast<size_t>(nb) + 1, 0), n_wall(n_share.size(), 0);
#pragma omp parallel for schedule(static)
        for (long b = 0; b < nb; ++b)
            for (long c = cc_first[b]; c < cc_first[b + 1]; ++c) {
                const CoupledCell& cc = coupled_[c];
                if (!updated(cc) || cc.count == 0) continue;
                n_share[b + 1] += cc.count;
                n_wall[b + 1] += wall_links_ && has_interior_links(cc.cell);
            }
        // The blocks holding such a cell get a wall record (wall_slot_, in block order): per
        // such cell, its first sphere's u_s (wall_us_) and its moving-wall momentum (wall_,
        // written by the sweep before it is read: it only grows).
        wall_slot_.assign(block_slot_.size(), -1);
        long nwb = 0;
        for (long b = 0; b < nb; ++b) {
            if (n_wall[b + 1] > 0) wall_slot_[block_id[b]] = int(nwb++);
            n_share[b + 1] += n_share[b];
            n_wall[b + 1] += n_wall[b];
        }
        wall_us_.resize(static_cast<size_t>(3 * kLanes * nwb));
        if (wall_.size() < wall_us_.size()) wall_.resize(wall_us_.size());
        force_shares_.resize(static_cast<size_t>(n_share[nb]));
        wall_shares_.resize(static_cast<size_t>(n_wall[nb]));
        const bool spin = cfg_.link_velocity;
#pragma omp parallel
        {
#pragma omp for schedule(static) nowait
        for (long b = 0; b < nb; ++b) {
            // the block's records are made here, then written out whole (with streaming stores
            // on large lattices: the old records need not be read first)
            alignas(64) float rec[kSolidFields * kLanes];
            std::fill(rec, rec + kSolidFields * kLanes, 0.0f);
            std::fill(rec + kLanes, rec + 2 * kLanes, 1.0f);
            long ks = n_share[b], kw = n_wall[b];
            for (long c = cc_first[b]; c < cc_first[b + 1]; ++c) {
                const CoupledCell& cc = coupled_[c];
                const std::uint8_t fl = flags_[cc.cell];
                if (!(fl & kCoupled)) continue;  // a flagged solid cell
                // entries for the force reduction: updated cells only (not skipped interior ones)
                const bool entries = !(fl & kClosed) && cc.count > 0;
                if (entries && wall_links_ && has_interior_links(cc.cell)) {
                    const Share& sh = shares_[cc.first];
                    const long wo = wall_offset(cc.cell);
                    wall_shares_[kw++] = {int(wo), sphere_rank_[size_t(sh.pid)], {sh.r[0], sh.r[1], sh.r[2]}};
                    for (int q = 0; q < 3; ++q) wall_us_[size_t(wo + q * kLanes)] = sh.us[q];
                }
                const int mom = entries ? int(record_offset(cc.cell, kMomentFields)) : 0;
                double acc[kSolidFields] = {};
                acc[0] = double(cc.B);
                const double one_b = 1.0 - double(cc.B);
                acc[1] = one_b > 1e-12 ? (1.0 - double(cc.eps)) / one_b : 0.0;
                for (int q = 0; q < cc.count; ++q) {
                    const Share& sh = shares_[cc.first + q];
                    const double bs = sh.Bs;
                    const double ux = sh.us[0], uy = sh.us[1], uz = sh.us[2];
                    double ax = 0, ay = 0, az = 0, wx = 0, wy = 0, wz = 0;
                    if (spin) {
                        const double* om = &particles_.omega[3 * sh.pid];
                        wx = om[0];
                        wy = om[1];
                        wz = om[2];
                        ax = uy * wz - uz * wy;  // u_s x omega_s
                        ay = uz * wx - ux * wz;
                        az = ux * wy - uy * wx;
                    }
                    acc[2] += bs * (3.0 * ux - 1.5 * ax);
                    acc[3] += bs * (3.0 * uy - 1.5 * ay);
                    acc[4] += bs * (3.0 * uz - 1.5 * az);
                    acc[5] += bs * (4.5 * ux * ux + 0.375 * wx * wx);
                    acc[6] += bs * (4.5 * uy * uy + 0.375 * wy * wy);
                    acc[7] += bs * (4.5 * uz * uz + 0.375 * wz * wz);
                    acc[8] += bs * (4.5 * ux * uy + 0.375 * wx * wy);
                    acc[9] += bs * (4.5 * ux * uz + 0.375 * wx * wz);
                    acc[10] += bs * (4.5 * uy * uz + 0.375 * wy * wz);
                    acc[11] += bs * 0.375 * (wx * wx + wy * wy + wz * wz);
                    if (entries) {
                        ForceShare& fs = force_shares_[ks++];
                        fs.mom = mom;
                        fs.rank = sphere_rank_[size_t(sh.pid)];
                        fs.Bs = float(sh.Bs);
                        const double v[3] = {ux - 0.5 * ax, uy - 0.5 * ay, uz - 0.5 * az};
                        for (int k = 0; k < 3; ++k) {
                            fs.r[k] = sh.r[k];
                            fs.v[k] = float(v[k]);
                        }
                    }
                }
                float* const out = rec + cc.cell % kLanes;
                for (int q = 0; q < kSolidFields; ++q) out[q * kLanes] = float(acc[q]);
            }
            float* const dst = solid_.data() + b * kSolidFields * kLanes;
            if (stream_) {
                for (int q = 0; q < kSolidFields * kLanes; q += 16) stream_line(dst + q, rec + q);
            } else {
                std::copy(rec, rec + kSolidFields * kLanes, dst);
            }
        }
        fence_streams();
        }
    }

    // Force and torque on each sphere from the last sweep (paper Eqs. 11-12, on the particle):
    // F_p = -sum_cells dP, T_p = -sum_cells (x - x_p) x dP, summed per thread, then combined.
    // dP, the momentum that sphere s gave the fluid of a cell, B_s sum_i Omega^s_i c_i, is
    // closed form on D3Q19: sum_i (f_opp - f^eq_opp(rho, u) - f_i) c_i = rho u - 2 j and
    // sum_i f^eq_i(v_s,i) c_i = rho (u_s - (u_s x omega_s) / 2), so
    //   dP_s = B_s (F/2 - j + rho (u_s - (u_s x omega_s) / 2))   (j = sum c_i f_i, rho u = j + F/2)
    // with the cell's moments before collision (moments_) and u_s = u_p + omega_s x r at the
    // cell centre (u_s alone without link_velocity), plus, for the first sphere, the
    // moving-wall momentum of the links from skipped interior cells (interior_wall_links).
    // The reduction runs over force_shares_ and wall_shares_ (built with the solid sums): flat
    // loops without the per-cell loop over a varying number of spheres, the lookups of the
    // cell's flags and record, or entries for cells that are not updated. (Computing
    // u_s - (u_s x omega_s) / 2 here from the sphere's velocities instead of storing it made
    // the reduction slower in side-by-side runs during development: the loads of the spheres'
    // velocities cost more than the 12 bytes per entry they save.) The sums are kept by the
    // spheres' rank (rank_spheres), force and torque side by side, so that the entries, which
    // come in cell order, update sums that lie close together.
    void reduce_particle_forces() {
        const long np = particles_.size();
        if (thread_sums_.size() < size_t(omp_get_max_threads()))
            thread_sums_.resize(static_cast<size_t>(omp_get_max_threads()));
        const T* moments = moments_.data();
        const long ns = static_cast<long>(force_shares_.size());
        const long nw = static_cast<long>(wall_shares_.size());
        const auto add = [](double* fp, double* tp, const double (&r)[3], const double (&d)[3]) {
            fp[0] -= d[0];
            fp[1] -= d[1];
            fp[2] -= d[2];
            tp[0] -= r[1] * d[2] - r[2] * d[1];
            tp[1] -= r[2] * d[0] - r[0] * d[2];
            tp[2] -= r[0] * d[1] - r[1] * d[0];
        };
#pragma omp parallel
        {
            // each thread's sums (forces, then torques) are kept from one reduction to the
            // next, zero between them: no allocation, page faults or fill per step
            std::vector<double>& sums = thread_sums_[size_t(omp_get_thread_num())];
            if (sums.size() != size_t(6 * np)) sums.assign(static_cast<size_t>(6 * np), 0.0);
            double* const S = sums.data();  // per rank: force, then torque
#pragma omp for schedule(static) nowait
            for (long k = 0; k < ns; ++k) {
                const ForceShare& fs = force_shares_[k];
                const T* mom = moments + fs.mom;
                const double rho = double(mom[3 * kLanes]);
                const double Bs = fs.Bs;
                const double r[3] = {fs.r[0], fs.r[1], fs.r[2]};
                double d[3];
                for (int q = 0; q < 3; ++q) d[q] = Bs * (double(mom[q * kLanes]) + rho * double(fs.v[q]));
                add(S + 6 * fs.rank, S + 6 * fs.rank + 3, r, d);
            }
#pragma omp for schedule(static) nowait
            for (long k = 0; k < nw; ++k) {
                const WallShare& ws = wall_shares_[k];
                const double r[3] = {ws.r[0], ws.r[1], ws.r[2]};
                double d[3];
                for (int q = 0; q < 3; ++q) d[q] = double(wall_[long(ws.wall) + q * kLanes]);
                add(S + 6 * ws.rank, S + 6 * ws.rank + 3, r, d);
            }
            // the threads' sums combined in parallel, each component in thread order, and
            // set back to zero
#pragma omp barrier
            const int team = omp_get_num_threads();
#pragma omp for schedule(static)
            for (long q = 0; q < np; ++q) {
                double a[6] = {};
                for (int u = 0; u < team; ++u) {
                    double* const t = thread_sums_[size_t(u)].data() + 6 * q;
                    for (int i = 0; i < 6; ++i) {
                        a[i] += t[i];
                        t[i] = 0.0;
                    }
                }
                const size_t p = size_t(3 * long(rank_sphere_[size_t(q)]));
                for (int i = 0; i < 3; ++i) {
                    forces_[p + i] = a[i];
                    torques_[p + i] = a[3 + i];
                }
            }
        }
    }

    // The spheres' order in the force reduction's sums (sphere_rank_, and its inverse
    // rank_sphere_): by the row (y, z) of the cell holding the centre, in the order of the
    // sweep, and by index within a row. The entries come in cell order, so that one stretch of
    // them updates the sums of the spheres near one stretch of rows, which then stay in the
    // caches. In sphere order, as YADE numbers them, the spheres near a row are spread over
    // all the sums (`bash bench/side_by_side.sh 0bc4b7e`, the 120^3 packing of 21 008 spheres
    // created at random places, 2 threads: packing 108-113 -> 117-120 MLUPS in float, the
    // forces unchanged to the last bit). A counting sort: linear in the spheres and the rows.
    void rank_spheres(const std::array<bool, 3>& periodic) {
        const long np = particles_.size();
        const long ny = ny_, nz = nz_;
        const auto cell_of = [&](double x, int k, long n) {
            double v = periodic[k] ? x - double(n) * std::floor(x / double(n)) : x;
            v = std::min(std::max(v, 0.0), double(n - 1));
            return static_cast<long>(v);
        };
        std::vector<long> row(static_cast<size_t>(np)), first(static_cast<size_t>(ny * nz + 1), 0);
        for (long q = 0; q < np; ++q) {
            const double* x = &particles_.pos[3 * q];
            row[size_t(q)] = cell_of(x[1], 1, ny) + ny * cell_of(x[2], 2, nz);
            ++first[size_t(row[size_t(q)] + 1)];
        }
        for (size_t r = 1; r < first.size(); ++r) first[r] += first[r - 1];
        sphere_rank_.resize(static_cast<size_t>(np));
        rank_sphere_.resize(static_cast<size_t>(np));
        for (long q = 0; q < np; ++q) {
            const long k = first[size_t(row[size_t(q)])]++;
            sphere_rank_[size_t(q)] = int(k);
            rank_sphere_[size_t(k)] = int(q);
        }
    }

    // m[0] = rho - 1, m[1..3] = u of the stored (post-collision) state of cell c.
    inline void stored_moments(long c, double (&m)[4]) const {
        double drho = 0, j[3] = {0, 0, 0};
        for (int i = 0; i < Q; ++i) {
            const double v = double(a_[at(i, c)]);
            drho += v;
            for (int k = 0; k < 3; ++k) j[k] += L::c[i][k] * v;
        }
        m[0] = drho;
        for (int k = 0; k < 3; ++k) m[1 + k] = (j[k] - 0.5 * cfg_.body_force[k]) / (1.0 + drho);
    }

    // The links from closed cells or through wall faces in a SIMD block of the sweep (cells
    // c0.., a junction block too, no pressure-face links), after the plain gather: a lane whose upstream cell in direction i
    // is closed (bit i of bounce_links_) takes the half-way bounce-back f*_opp(i) of its own
    // cell, and if that cell is a skipped interior one (bit i of interior_links_) also the
    // moving-wall term of its first sphere, whose momentum goes to wall_; as on the general
    // path (gather, interior_wall_links), lane by lane in vector form. Closed lanes are set to
    // the rest state, so that the block's collision stays finite and counts no bad density
    // there (keep_closed puts their state back before the block is stored).
    void closed_links(const T* src, long c0, T (&f)[Q][kLanes], unsigned closed, unsigned open,
                      std::uint8_t any) {
        if (closed) {
            const T zero[kLanes] = {};
            for (int i = 0; i < Q; ++i) blend_lanes(f[i], zero, closed);
        }
        if (!(any & kSlow)) return;
        unsigned bounce[Q], inner[Q];
        lanes_by_bit<T>(bounce_links_.data() + c0, bounce);
        lanes_by_bit<T>(interior_links_.data() + c0, inner);
        unsigned any_inner = 0;
#pragma GCC unroll 18
        for (int i = 1; i < Q; ++i) {
            const unsigned m = bounce[i] & open;
            if (m) blend_lanes(f[i], src + at(L::opp(i), c0), m);  // half-way bounce-back
            inner[i] &= open;
            any_inner |= inner[i];
        }
        if (!any_inner) return;
        // Cells with interior links are coupled, and their block has a wall record.
        const long wo = wall_offset(c0);
        T dP[3][kLanes];
        moving_wall<kLanes>(f, inner, wall_us_.data() + wo, dP);
        // only the block's lanes in this row: the others may be another row's (lanes without a
        // wall entry are written too; they are not read)
        T* wdst = wall_.data() + wo;
        for (int k = 0; k < 3; ++k) store_lanes(wdst + k * kLanes, dP[k], open);
    }

    // The closed lanes of a SIMD block get their state back (rho - 1 in f~_0 from the source
    // array, 0 for the others, see sync_closed), so that the block is stored whole.
    static void keep_closed(const T* src, long c0, T (&f)[Q][kLanes], unsigned closed) {
        blend_lanes(f[0], src + c0, closed);
        const T zero[kLanes] = {};
#pragma GCC unroll 18
        for (int i = 1; i < Q; ++i) blend_lanes(f[i], zero, closed);
    }

    // The plain gather of a SIMD block that is not a junction block (see the sweep): a full
    // block of one row, or a block at a row end, where periodic x wraps the upstream x of the
    // links with c_x != 0.
    __attribute__((always_inline)) inline void gather_block(const T* src, const long (&srow)[Q], int xb, int l0, int l1, std::uint8_t any,
                             T (&f)[Q][kLanes]) const {
        if (l0 == 0 && l1 == kLanes && !(any & kWrapX)) {
#pragma GCC unroll 19
            for (int i = 0; i < Q; ++i) {
                const T* sp = src + srow[i] + xb;
                __builtin_prefetch(sp + kPrefetchLines * kLanes, 0, 0);
                for (int l = 0; l < kLanes; ++l) f[i][l] = sp[l];
            }
            return;
        }
#pragma GCC unroll 19
        for (int i = 0; i < Q; ++i) {
            const int cx = L::c[i][0];
            const T* sp = src + srow[i] + xb;
            // lanes whose upstream x lies in the row: [l0 + (cx > 0), l1 - (cx < 0))
            const int a = std::max(l0, cx - xb), b = std::min(l1, nx_ + cx - xb);
            load_lanes(f[i], sp, lane_mask(a, b));
            if (cx != 0) {  // the one cell whose upstream wraps around
                const int l = (cx > 0 ? 0 : nx_ - 1) - xb;
                if (l >= l0 && l < l1) f[i][l] = src[srow[i] + cx + (cx > 0 ? nx_ - 1 : 0)];
            }
        }
    }

    // The collision of a SIMD block of cells c0.. (lanes l0..l1 of the row), with the solid
    // term if any of its cells is coupled.
    template <bool Forced>
    __attribute__((always_inline)) inline long collide_block(T (&f)[Q][kLanes], long c0, std::uint8_t any, int l0, int l1, T om_p, T om_m,
                              const T (&FL)[3][kLanes], T lo, T hi) {
        if (!(any & kCoupled)) return collide<T, Forced, kLanes>(f, om_p, om_m, FL, lo, hi);
        const long b = block_slot_[c0 / kLanes];
        // The records of the coupled blocks a thread meets come one after the other in memory;
        // the hardware prefetchers, busy with the 38 population streams, do not fetch them in
        // time, so ask for the record kRecordPrefetchBlocks coupled blocks ahead, all its lines.
        const long ahead = (b + kRecordPrefetchBlocks) * kSolidFields * kLanes;
        if (ahead < long(solid_.size())) {
            const float* pr = solid_.data() + ahead;
#pragma GCC unroll 12
            for (int q = 0; q < kSolidFields; ++q) __builtin_prefetch(pr + q * kLanes, 0, 0);
        }
        return collide_coupled<Forced, kLanes>(f, solid_.data() + b * kSolidFields * kLanes,
                                               moments_.data() + b * kMomentFields * kLanes, l0, l1, om_p, om_m,
                                               FL, lo, hi);
    }

    // Stores a SIMD block: whole lines with streaming stores where the block is full and the
    // arrays are large, the lanes l0..l1 otherwise.
    __attribute__((always_inline)) inline void store_block(T* dst, long c0, const T (&f)[Q][kLanes], int l0, int l1) const {
        if (l0 == 0 && l1 == kLanes && stream_) {
#pragma GCC unroll 19
            for (int i = 0; i < Q; ++i) stream_line(dst + at(i, c0), f[i]);
        } else {
#pragma GCC unroll 19
            for (int i = 0; i < Q; ++i) store_lanes(dst + at(i, c0), f[i], lane_mask(l0, l1));
        }
    }

    // The closed links of a junction block (cells c0.., whole), as closed_block sets them; returns
    // its closed lanes. Apart from the sweep's main path, which it would otherwise make larger.
    __attribute__((noinline)) unsigned junction_links(const T* src, long c0, T (&f)[Q][kLanes], std::uint8_t any) {
        unsigned closed = 0;
        for (int l = 0; l < kLanes; ++l) closed |= (flags_[c0 + l] & kClosed) ? 1u << l : 0u;
        closed_links(src, c0, f, closed, lane_mask(0, kLanes) & ~closed, any);
        return closed;
    }

    // A SIMD block (not a junction block, no face links) with closed cells in it or upstream:
    // gathered, given the links from closed cells (closed_links), collided, its closed lanes
    // given their state back (keep_closed) and stored whole. A block of closed cells only is
    // left as it is. Kept apart from the sweep's main path, whose blocks have no such cells.
    template <bool Forced>
    __attribute__((noinline)) long closed_block(const T* src, T* dst, long row, int xb, int l0, int l1,
                                                const long (&srow)[Q], std::uint8_t any, T om_p, T om_m,
                                                const T (&FL)[3][kLanes], T lo, T hi) {
        const std::uint8_t* frow = flags_.data() + row;
        unsigned closed = 0;  // lanes of closed cells: not updated
        for (int l = l0; l < l1; ++l) closed |= (frow[xb + l] & kClosed) ? 1u << l : 0u;
        const unsigned open = lane_mask(l0, l1) & ~closed;
        if (!open) return 0;
        T f[Q][kLanes];
        gather_block(src, srow, xb, l0, l1, any, f);
        closed_links(src, row + xb, f, closed, open, any);
        const long bad = collide_block<Forced>(f, row + xb, any, l0, l1, om_p, om_m, FL, lo, hi);
        if (closed) keep_closed(src, row + xb, f, closed);
        store_block(dst, row + xb, f, l0, l1);
        return bad;
    }

    // A SIMD block with cells on a face of the domain (wall or pressure faces): its cells on the
    // face take their links by the general rules, lane by lane (gather), then the block takes the SIMD
    // collision like any other (with the solid term if a lane is coupled). Lanes outside the
    // row hold the rest state and are not stored. Blocks with closed cells, or with moving-wall
    // links from skipped interior cells, keep the per-cell path, as does general_links_only
    // (the reference the tests compare with). Before, every cell of such a block took the
    // per-cell path, collision included: with walls across the rows (x) the first and last
    // block of every row, which made a 120^3 lattice with walls 2.7x slower than a periodic one.
    template <bool Forced>
    __attribute__((noinline)) long face_block(const T* src, T* dst, long row, int y, int z, int xb, int l0, int l1,
                                              const long (&srow)[Q], std::uint8_t any, T om_p, T om_m,
                                              const T (&FL)[3][kLanes], T lo, T hi) {
        // the plain gather (in its per-lane form, lanes outside the row zero), then the lanes
        // with links that need a rule taken again by gather
        T f[Q][kLanes];
        gather_block(src, srow, xb, l0, l1, std::uint8_t(any | kWrapX), f);
        if (!bounce_links_.empty())  // links through walls, or from closed cells
            closed_links(src, row + xb, f, 0u, lane_mask(l0, l1), any);
        const std::uint8_t* frow = flags_.data() + row;
        for (int l = l0; l < l1; ++l) {
            if (!(frow[xb + l] & kFace)) continue;
            T g[Q][1];
            gather(src, xb + l, y, z, row + xb + l, srow, g);
            for (int i = 0; i < Q; ++i) f[i][l] = g[i][0];
        }
        const long bad = collide_block<Forced>(f, row + xb, any, l0, l1, om_p, om_m, FL, lo, hi);
        store_block(dst, row + xb, f, l0, l1);
        return bad;
    }

    // In a row with closed cells, the lines that closed_block reads beyond the plain gather (the
    // block's own lines, for the bounce-back, and its wall record) are asked for
    // kClosedPrefetchBlocks blocks ahead: the gathers have not brought the own lines in where
    // the upstream rows lie ahead of the sweep.
    void closed_prefetch(const T* src, long row, int xb) const {
        const int xp = xb + kClosedPrefetchBlocks * kLanes;
        if (xp < 0 || xp + kLanes > nx_) return;
        const std::uint8_t* frow = flags_.data() + row;
        std::uint8_t ahead = 0;
        for (int l = 0; l < kLanes; ++l) ahead |= frow[xp + l];
        if (!(ahead & (kSlow | kClosed)) || (ahead & kFace)) return;
#pragma GCC unroll 19
        for (int i = 0; i < Q; ++i) __builtin_prefetch(src + at(i, row + xp), 0, 0);
        // (wall records exist only where coupled cells have closed neighbours)
        const int ws = (ahead & kSlow) && (ahead & kCoupled) ? wall_slot_[(row + xp) / kLanes] : -1;
        if (ws < 0) return;
        const long wo = long(ws) * 3 * kLanes;
        for (int k = 0; k < 3; ++k) {
            __builtin_prefetch(wall_us_.data() + wo + k * kLanes, 0, 0);
            __builtin_prefetch(wall_.data() + wo + k * kLanes, 1, 0);
        }
    }

    // One pull-stream-collide sweep from a_ into b_. Returns the number of cells whose density
    // left the allowed range or became non-finite (the comparison is false for NaN).
    template <bool Forced>
    long sweep() {
        const T* src = a_.data();
        T* dst = b_.data();
        const T om_p = om_p_, om_m = om_m_;
        const T lo = T(cfg_.rho_min), hi = T(cfg_.rho_max);
        T F1[3][1], FL[3][kLanes];  // the body force, for one lane and for a block
        for (int k = 0; k < 3; ++k) {
            F1[k][0] = T(cfg_.body_force[k]);
            for (int l = 0; l < kLanes; ++l) FL[k][l] = F1[k][0];
        }
        long bad = 0;
#pragma omp parallel reduction(+ : bad)
        {
#pragma omp for collapse(2) schedule(static) nowait
        for (int z = 0; z < nz_; ++z)
            for (int y = 0; y < ny_; ++y) {
                const long row = idx(0, y, z);
                long srow[Q];
                row_sources(y, z, srow);
                // rows with closed cells or their neighbours (only lattices with closed cells
                // have link masks): their blocks ask for what closed_block reads ahead
                bool row_closed = false;
                if (!bounce_links_.empty()) {
                    std::uint8_t a = 0;
                    for (int x = 0; x < nx_; ++x) a |= flags_[row + x];
                    row_closed = (a & (kSlow | kClosed)) != 0;
                }
                auto update = [&](int x) {
                    const long c = row + x;
                    const std::uint8_t fl = flags_[c];
                    if (fl & kClosed) return;
                    T f[Q][1];
                    std::uint32_t inner = 0;
                    gather(src, x, y, z, c, srow, f, &inner);
                    if (fl & kCoupled) {
                        // only a cell with links from skipped interior cells has a wall record
                        const long wo = wall_links_ && has_interior_links(c) ? wall_offset(c) : -1;
                        T dP_wall[3][1] = {{T(0)}, {T(0)}, {T(0)}};
                        if (wo >= 0) interior_wall_links(f, inner, wall_us_.data() + wo, dP_wall);
                        bad += collide_coupled<Forced, 1>(f, solid_record(c), moments_.data() + record_offset(c, kMomentFields),
                                                          0, 1, om_p, om_m, F1, lo, hi);
                        if (wo >= 0)
                            for (int k = 0; k < 3; ++k) wall_[wo + k * kLanes] = dP_wall[k][0];
                    } else {
                        bad += collide<T, Forced, 1>(f, om_p, om_m, F1, lo, hi);
                    }
                    for (int i = 0; i < Q; ++i) dst[at(i, c)] = f[i][0];
                };
                // The row is swept in blocks of kLanes cells aligned to cache lines of the arrays
                // (cell index a multiple of kLanes), the first and last blocks partial. Every block
                // goes through the SIMD collision (with the solid term if any of its cells is
                // coupled): the links from closed cells (skipped interior cells, flagged solids)
                // and through wall faces are set per lane after the gather (closed_links), and
                // closed lanes are not stored; a block of closed cells only is skipped. The cells
                // on a pressure face take their links lane by lane (face_block); so do all cells of
                // a block with such a cell and closed or moving-wall lanes, collision included.
                // Lanes outside the row hold the rest state (f~ = 0, always a valid density),
                // have no sphere and are not stored.
                // Rows follow each other in memory, so the last block of a row and the first
                // of the next are one block of the arrays: unless a cell has a pressure-face link
                // (junction_block), the row's last block takes both rows' lanes,
                // whole (one collision instead of two half-empty ones, and streaming stores),
                // and the next row starts after it.
                const std::uint8_t* frow = flags_.data() + row;
                const int head = int((kLanes - row % kLanes) % kLanes);
                const long rix = y + long(ny_) * z;  // row index
                const bool skip_head = head > 0 && rix > 0 && junction_block(row - (kLanes - head));
                // (rows of at least a block: the block then ends in the next row)
                const bool tail_split = (row + nx_) % kLanes != 0 && rix + 1 < long(ny_) * nz_ && nx_ >= kLanes;
                const std::uint8_t tail_any = tail_split ? any_flag(row + nx_ - (row + nx_) % kLanes) : 0;
                const bool join_tail = tail_split && junction_flags(tail_any);
                for (int xb = head > 0 ? (skip_head ? head : head - kLanes) : 0; xb < nx_; xb += kLanes) {
                    const bool junction = join_tail && xb + kLanes > nx_;
                    const int l0 = junction ? 0 : std::max(0, -xb);
                    const int l1 = junction ? kLanes : std::min(kLanes, nx_ - xb);
                    std::uint8_t any = junction ? tail_any : 0;  // (the junction's flags are known)
                    if (!junction)
                        for (int l = l0; l < l1; ++l) any |= frow[xb + l];
                    if (row_closed) closed_prefetch(src, row, xb);
                    // (a block with closed cells, or one whose coupled cells have moving-wall links)
                    const bool per_cell_faces =
                        cfg_.general_links_only || (any & kClosed) || (wall_links_ && (any & kCoupled));
                    if (any & kFace) {
                        // the source lines ahead are asked for here too, so that the blocks
                        // after cells on the per-cell path do not wait on them
#pragma GCC unroll 19
                        for (int i = 0; i < Q; ++i)
                            __builtin_prefetch(src + srow[i] + xb + kPrefetchLines * kLanes, 0, 0);
                        if (per_cell_faces)
                            for (int l = l0; l < l1; ++l) update(xb + l);
                        else
                            bad += face_block<Forced>(src, dst, row, y, z, xb, l0, l1, srow, any, om_p, om_m, FL, lo, hi);
                        continue;
                    }
                    if (!junction && (any & (kSlow | kClosed))) {  // closed cells in the block or upstream
                        bad += closed_block<Forced>(src, dst, row, xb, l0, l1, srow, any, om_p, om_m, FL, lo, hi);
                        continue;
                    }
                    T f[Q][kLanes];
                    if (junction) {
                        // lanes [0, k) are x = xb.. of this row, lanes [k, kLanes) x = 0.. of the
                        // next; a link wraps around periodic x at x = nx - 1 (c_x < 0) and at
                        // x = 0 of the next row (c_x > 0), reading the other end of its row
                        const int k = nx_ - xb;
                        long snext[Q];
                        row_sources(y + 1 < ny_ ? y + 1 : 0, y + 1 < ny_ ? z : z + 1, snext);
#pragma GCC unroll 19
                        for (int i = 0; i < Q; ++i) {
                            const int cx = L::c[i][0];
                            const T* pa = src + srow[i] + xb;
                            const T* pb = src + snext[i] - k;
                            unsigned ma = lane_mask(0, k), mb = lane_mask(k, kLanes), mw = 0;
                            const T* pw = pa;
                            if (cx < 0) {
                                ma &= ~(1u << (k - 1));
                                mw = 1u << (k - 1);
                                pw = pa - nx_;
                            } else if (cx > 0) {
                                mb &= ~(1u << k);
                                mw = 1u << k;
                                pw = pb + nx_;
                            }
                            load_lanes3(f[i], pa, ma, pb, mb, pw, mw);
                        }
                    } else {
                        gather_block(src, srow, xb, l0, l1, any, f);
                    }
                    // a junction block with closed cells in it or upstream (walls across the rows:
                    // the two cells next to the x faces) takes them as closed_block does
                    const unsigned closed = junction && (any & (kSlow | kClosed)) ? junction_links(src, row + xb, f, any) : 0u;
                    bad += collide_block<Forced>(f, row + xb, any, l0, l1, om_p, om_m, FL, lo, hi);
                    if (closed) keep_closed(src, row + xb, f, closed);
                    store_block(dst, row + xb, f, l0, l1);
                }
            }
        fence_streams();
        }
        return bad;
    }

    // First fluid cell of the new state b_ whose density is out of range (collision conserves
    // the density, so the post-collision sum equals the value checked in the sweep).
    long first_bad_cell() const {
        for (long c = 0; c < n_; ++c) {
            if (flags_[c] & kClosed) continue;
            T drho = 0;
            for (int i = 0; i < Q; ++i) drho += b_[at(i, c)];
            const T rho = T(1) + drho;
            if (!(rho > T(cfg_.rho_min) && rho < T(cfg_.rho_max))) return c;
        }
        return 0;
    }

    [[noreturn]] void report_instability(long c, long count) const {
        // The failing step's density of the cell (collision conserves it, so b_ holds it).
        double drho = 0;
        for (int i = 0; i < Q; ++i) drho += double(b_[at(i, c)]);
        const double rho_new = 1.0 + drho;
        const Diagnostics d = diagnostics();
        std::ostringstream s;
        s << "lattice step " << steps_ + 1 << ": density " << fmt(rho_new) << " at cell "
          << cell_name(c) << " is " << (std::isfinite(rho_new) ? "outside" : "not finite, outside")
          << " the allowed range (" << fmt(cfg_.rho_min) << ", " << fmt(cfg_.rho_max) << ") ("
          << count << " cell" << (count > 1 ? "s" : "") << " in all); the run is stopped and the state of step " << steps_ << " is kept. ";
        s << "Likely cause: ";
        if (d.max_mach > 0.3)
            s << "the lattice Mach number reached " << fmt(d.max_mach)
              << " (> 0.3), beyond what lattice Boltzmann models; lower the velocity, the forcing "
                 "or the time step.";
        else if (cfg_.collision == Collision::BGK && cfg_.tau - 0.5 < 0.01)
            s << "tau - 1/2 = " << fmt(cfg_.tau - 0.5)
              << " is below 0.01, where BGK is unstable; use TRT or a larger tau.";
        else if (cfg_.boundary[0] == Boundary::Pressure || cfg_.boundary[1] == Boundary::Pressure ||
                 cfg_.boundary[2] == Boundary::Pressure)
            s << "the pressure drop (rho_low = " << fmt(cfg_.rho_low) << ", rho_high = "
              << fmt(cfg_.rho_high) << ") or the forcing drives the flow too hard (max Mach "
              << fmt(d.max_mach) << ").";
        else
            s << "the forcing or the initial state drives the flow too hard (max Mach "
              << fmt(d.max_mach) << ", tau = " << fmt(cfg_.tau) << ").";
        throw InstabilityError(s.str());
    }

    LatticeConfig cfg_;
    int nx_ = 1, ny_ = 1, nz_ = 1;
    long n_ = 1;
    long stride_ = 1;       // distance between two directions' arrays, see padded_stride
    std::vector<T, LineAligned<T>> a_, b_;  // post-collision populations (shifted), at(i, cell)
    std::vector<std::uint8_t> flags_;
    // Per cell with closed neighbours: bit i set if the upstream cell of direction i is closed
    // (bounce_links_) or a skipped interior cell (interior_links_); see classify_cell. Empty
    // while the lattice has no closed cell (link_masks).
    std::vector<std::uint32_t> bounce_links_, interior_links_;
    // Partially saturated cells.
    ParticleSet particles_;
    std::vector<CoupledCell> coupled_;
    std::vector<Share> shares_;
    CouplingWorkspace work_;
    std::vector<int> slot_;        // per cell: index into coupled_, -1 if not coupled
    std::vector<long> interior_;   // skipped cells inside spheres
    bool wall_links_ = false;       // interior_ is not empty: cells with interior links get wall records
    std::vector<double> forces_, torques_;
    std::vector<int> sphere_rank_, rank_sphere_;  // see rank_spheres
    std::vector<std::vector<double>> thread_sums_;  // per thread, see reduce_particle_forces
    // One record per coupled cell (index = slot), in cell order like the sweep: the solid sums
    // (B, force scale, L, T, R in float, as the shares' velocities are; solid_sums) and what
    // the spheres' momentum needs of the last sweep (F/2 - j, rho; collide_coupled).
    static constexpr int kSolidFields = 12;
    static constexpr int kMomentFields = 4;
    std::vector<int> block_slot_;  // per SIMD block of cells: its records' index, -1 if none
    std::vector<float, LineAligned<float>> solid_;
    std::vector<T, LineAligned<T>> moments_;
    // Per block holding a coupled cell with links from skipped interior cells: its wall record's index
    // (-1 if none); per such cell, in block layout like solid_: the first sphere's u_s and the
    // moving-wall momentum dP_wall of its links from skipped interior cells.
    std::vector<int> wall_slot_;
    std::vector<float, LineAligned<float>> wall_us_;
    std::vector<T> wall_;
    // What the force reduction needs of one sphere of one updated coupled cell: where the
    // cell's moments are, the sphere's rank (rank_spheres), B_s, the cell centre relative to
    // the sphere r and u_s - (u_s x omega_s) / 2 (u_s at the cell centre; u_s without
    // link_velocity); and of the first sphere of a cell with a closed neighbour: its entry in
    // wall_, the sphere's rank and r.
    struct ForceShare {
        int mom, rank;
        float Bs, r[3], v[3];
    };
    struct WallShare {
        int wall, rank;
        float r[3];
    };
    std::vector<ForceShare, LineAligned<ForceShare>> force_shares_;
    std::vector<WallShare> wall_shares_;
    CouplingStats stats_;
    T om_p_ = 1, om_m_ = 1;
    bool stream_ = false;   // full blocks are written with streaming stores (large lattices)
    bool stream_moments_ = false;  // so are full blocks of moments_ (see solid_sums)
    long steps_ = 0;
};

void check_finite_positive(const char* name, double v, const char* what) {
    if (!std::isfinite(v) || v <= 0.0)
        throw ConfigError(std::string(name) + " = " + fmt(v) + " is not allowed: " + what +
                          " must be a finite number > 0");
}

}  // namespace

long LatticeBase::cells() const {
    const auto& s = config().shape;
    return static_cast<long>(s[0]) * s[1] * s[2];
}

long LatticeBase::index(int x, int y, int z) const {
    const auto& s = config().shape;
    return x + static_cast<long>(s[0]) * (y + static_cast<long>(s[1]) * z);
}

void validate(const LatticeConfig& c) {
    for (int k = 0; k < 3; ++k)
        if (c.shape[k] < 1)
            throw ConfigError(std::string("shape[") + std::to_string(k) + "] (" + axis_name(k) +
                              ") = " + std::to_string(c.shape[k]) +
                              " is not allowed: each dimension must be >= 1 cell");
    const double cells = double(c.shape[0]) * c.shape[1] * c.shape[2];
    if (cells > 4e9)
        throw ConfigError("shape has " + fmt(cells) + " cells; at most 4e9 are supported");
    if (!std::isfinite(c.tau) || c.tau <= 0.5)
        throw ConfigError("tau = " + fmt(c.tau) +
                          " is not allowed: the relaxation time must be > 1/2 (lattice viscosity "
                          "(tau - 1/2)/3 must be positive); tau >= 0.51 is comfortably stable");
    if (c.collision == Collision::TRT)
        check_finite_positive("magic", c.magic, "the TRT magic parameter (default 3/16)");
    if (c.streaming_stores < -1 || c.streaming_stores > 1)
        throw ConfigError("streaming_stores = " + std::to_string(c.streaming_stores) +
                          " is not allowed: use -1 (automatic), 0 (never) or 1 (always)");
    int pressure_axes = 0;
    for (int k = 0; k < 3; ++k) {
        const auto b = static_cast<int>(c.boundary[k]);
        if (b < 0 || b > 2)
            throw ConfigError(std::string("boundary[") + axis_name(k) + "] = " + std::to_string(b) +
                              " is not allowed: use periodic, wall or pressure");
        if (c.boundary[k] == Boundary::Pressure) ++pressure_axes;
    }
    if (pressure_axes > 1)
        throw ConfigError("boundary: " + std::to_string(pressure_axes) +
                          " axes have pressure faces; only one flow axis may carry them");
    if (!std::isfinite(c.rho_min) || !std::isfinite(c.rho_max) || c.rho_min < 0.0 ||
        !(c.rho_min < 1.0) || !(c.rho_max > 1.0))
        throw ConfigError("rho_min = " + fmt(c.rho_min) + ", rho_max = " + fmt(c.rho_max) +
                          " are not allowed: they must be finite with 0 <= rho_min < 1 < rho_max");
    for (const auto& [name, v] : {std::pair<const char*, double>{"rho_low", c.rho_low},
                                  std::pair<const char*, double>{"rho_high", c.rho_high}})
        if (!std::isfinite(v) || v <= c.rho_min || v >= c.rho_max)
            throw ConfigError(std::string(name) + " = " + fmt(v) +
                              " is not allowed: the boundary density must lie in (rho_min, "
                              "rho_max) = (" + fmt(c.rho_min) + ", " + fmt(c.rho_max) +
                              "); a pressure drop dp (lattice) needs rho_low - rho_high = 3 dp");
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(c.body_force[k]) || std::abs(c.body_force[k]) > 0.1)
            throw ConfigError(std::string("body_force[") + axis_name(k) + "] = " +
                              fmt(c.body_force[k]) +
                              " is not allowed: the force per volume (lattice units) must be "
                              "finite with |F| <= 0.1 (larger forcing breaks low-Mach flow)");
}

void LatticeBase::write_vti(const std::string& path, double spacing,
                            std::array<double, 3> origin) const {
    std::vector<double> rho, u;
    macroscopic(rho, u);
    const auto solid_mask = solid();
    VtiField frho{"density", 1, rho};
    VtiField fp{"pressure_deviation", 1, std::vector<double>(rho.size())};
    VtiField fs{"solid", 1, std::vector<double>(rho.size())};
    for (size_t c = 0; c < rho.size(); ++c) {
        fp.data[c] = L::cs2 * (rho[c] - 1.0);
        fs.data[c] = solid_mask[c];
    }
    VtiField fu{"velocity", 3, std::move(u)};
    const auto& s = config().shape;
    lbm::write_vti(path, s[0], s[1], s[2], spacing, origin, {frho, fp, fu, fs},
                   precision() == Precision::Float);
}

std::unique_ptr<LatticeBase> make_lattice(const LatticeConfig& config, Precision precision) {
    if (precision == Precision::Float) return std::make_unique<LatticeImpl<float>>(config);
    return std::make_unique<LatticeImpl<double>>(config);
}

void set_num_threads(int n) {
    if (n < 1) throw ConfigError("threads = " + std::to_string(n) + " must be >= 1");
#ifdef _OPENMP
    omp_set_num_threads(n);
#endif
}

int num_threads() {
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

}  // namespace lbm
