// The sweep: one pull-stream-collide update of every cell, from the populations of the last
// step (pop.a) into the next (pop.b), in SIMD blocks of simd::lanes<T> cells along the rows.
// A block's links come from the plain gather, the bounce-back masks (closed cells, wall faces)
// or, lane by lane, the general rules (pressure faces); its collision is the fluid one or, if a
// cell is coupled, the partially saturated one with the block's records. The sweep owns no
// state: it is a view of the lattice's pieces for one step.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "boundary/links.hpp"
#include "boundary/rules.hpp"
#include "detail/simd.hpp"
#include "grid.hpp"
#include "kernels/collide.hpp"
#include "kernels/collide_psc.hpp"
#include "lbm/config.hpp"
#include "psc/coupling.hpp"
#include "storage.hpp"

namespace lbm {

// What one sweep does with the populations (storage.hpp): the two-array pull (Pull), or in
// place, from the canonical form to the pushed one (Push: the pull of Pull, the result pushed
// to the neighbours) or back (Local: each cell reads and writes its own places).
enum class Pass { Pull, Push, Local };

// In-place streaming with pressure faces: the 19 incoming populations of each cell with a
// pressure-face link, taken by the general rules before the sweep (a cell's rule reads its
// neighbours' places, which the in-place sweep overwrites), and its links from skipped interior
// cells. slot: per cell, its entry (-1 for the others).
template <class T>
struct FaceInflow {
    std::vector<int> slot;
    std::vector<long> cells;
    std::vector<T> f;  // entry k, direction i: f[k * 19 + i]
    std::vector<std::uint32_t> inner;
};

template <class T>
struct Sweep {
    using L = D3Q19;
    static constexpr int Q = L::Q;
    // Cells per SIMD block: one 64-byte vector.
    static constexpr int kLanes = simd::lanes<T>;
    // The SIMD sweep asks for each source stream's line this many blocks ahead: with 19 streams
    // read and 19 written, the hardware prefetchers alone leave the core waiting on the loads.
    static constexpr int kPrefetchLines = 4;
    // Likewise for the records of solid sums of coupled blocks, and for what closed_block reads
    // beyond the plain gather (closed_prefetch).
    static constexpr int kRecordPrefetchBlocks = 2;
    static constexpr int kClosedPrefetchBlocks = 2;
    static constexpr int kSolidFields = Coupling<T>::kSolidFields;
    static constexpr int kMomentFields = Coupling<T>::kMomentFields;

    const LatticeConfig& cfg_;
    const Grid g_;
    Populations<T>& pop_;
    const CellLinks& lk_;
    Coupling<T>& cp_;
    const LinkRules<T> rules_;
    const T om_p_, om_m_;  // relaxation rates 1 / tau+ and 1 / tau-
    // The Smagorinsky model of LatticeConfig::smagorinsky (run<Forced, true>: every cell at its
    // own rates, see kernels/smagorinsky.hpp).
    const kernels::Smagorinsky<T> les_;
    const FaceInflow<T>* faces_ = nullptr;  // in place with pressure faces (Push, Local)

    Sweep(const LatticeConfig& cfg, const Grid& g, Populations<T>& pop, const CellLinks& lk, Coupling<T>& cp, T om_p,
          T om_m, const FaceInflow<T>* faces = nullptr)
        : cfg_(cfg), g_(g), pop_(pop), lk_(lk), cp_(cp), rules_{cfg, g, pop, lk}, om_p_(om_p), om_m_(om_m),
          les_{T(cfg.tau), T(18.0 * std::sqrt(2.0) * cfg.smagorinsky * cfg.smagorinsky), T(cfg.magic),
               cfg.collision == Collision::TRT},
          faces_(faces) {}

    // The flags of the kLanes cells from c0 (a multiple of kLanes), or-ed.
    inline std::uint8_t any_flag(long c0) const {
        std::uint8_t any = 0;
        for (int l = 0; l < kLanes; ++l) any |= lk_.flags[c0 + l];
        return any;
    }
    // Whether the block of cells from c0, which spans the end of a row and the start of the
    // next, is swept as one SIMD block (sweep): its rows are at least a block long, so that it
    // holds two rows only, and none of its cells needs the per-cell link rules.
    // (the block's flags are read only for rows of at least a block: a shorter row's block can
    // reach past the last cell)
    inline bool junction_block(long c0) const { return g_.nx >= kLanes && junction_flags(any_flag(c0)); }
    static bool junction_flags(std::uint8_t any) { return !(any & kFace); }

    // Links bounced back from skipped interior cells (bit i of `inner`) get the moving-wall
    // term of the sphere's velocity at the half-way point, f_i += 2 w_i rho0 (c_i . u_w) / cs^2;
    // the momentum the fluid takes from that wall, (f_i + f*_opp(i)) c_i, is returned in dP so
    // that it is booked on the sphere and momentum is conserved. At the half-way point
    // x - c_i / 2, u_w = u_s - omega x c_i / 2 with u_s at the cell centre, and c_i . (omega x c_i)
    // = 0, so c_i . u_w = c_i . u_s: only the first sphere's u_s enters, field q at us[q kLanes]
    // (cp_.wall_us, see solid_sums).
    void interior_wall_links(T (&f)[Q][1], std::uint32_t inner, const float* us,
                             T (&dP)[3][1]) const {
        unsigned lanes[Q];
        for (int i = 0; i < Q; ++i) lanes[i] = (inner >> i) & 1u;
        kernels::moving_wall<T, 1>(f, lanes, us, dP);
    }

    // Partially saturated cells (paper Eq. 8 with Eq. 9 and Eq. 10), for a block of W cells:
    //   f_i* = f_i + (1 - B) Omega^f_i + sum_s B_s Omega^s_i,
    //   Omega^s_i = f_opp(i) - f^eq_opp(i)(rho, u) + f^eq_i(rho, u_s) - f_i,
    // where Omega^f is the fluid collision (BGK or TRT, with the body force), B the total weight
    // and B_s each covering sphere's share of it. u_s is the sphere's velocity at the link
    // midpoint x + c_i/2 (Eq. 10) when link_velocity is set, at the cell centre otherwise.
    // The spheres enter through the per-cell sums of SolidTerm, computed once per geometry
    // update (solid_sums), the collision through collide_partial. What the spheres'
    // momentum needs of the fluid (rho and F/2 - j, see Coupling::reduce_forces) is kept per
    // coupled cell in cp_.moments (the caller keeps the moving-wall momentum dP_wall of the
    // interior links in cp_.wall).
    // The records are stored by SIMD block (see solid_sums): rec[q * kLanes + l] is field q
    // of lane l, mom[q * kLanes + l] receives moment q of lane l, for lanes l0 <= l < l1 (the
    // lanes of a block outside the row belong to other rows and are not stored). W = kLanes
    // is a block, whose fields are then whole vectors; W = 1 is the per-cell collision of the
    // general path (rec and mom pointing at its lane), with the same arithmetic.
    template <bool Forced, int W, bool Les>
    __attribute__((always_inline)) inline int collide_coupled(T (&f)[Q][W], const float* rec, T* mom, int l0, int l1, T om_p, T om_m,
                        const T (&F)[3][W], T lo, T hi) {
        kernels::SolidTerm<T, W> st;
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
        const int bad = kernels::collide_partial<T, Forced, W, Les>(f, om_p, om_m, Fs, lo, hi, st,
                                                                    T(cfg_.relax_covered_cells ? 1 : 0), les_);
        T m[kMomentFields][W];
        for (int l = 0; l < W; ++l) {
            for (int k = 0; k < 3; ++k) m[k][l] = (Forced ? T(0.5) * Fs[k][l] : T(0)) - st.j[k][l];
            m[3][l] = T(1) + st.drho[l];
        }
        if (W == kLanes && l0 == 0 && l1 == W && cp_.stream_moments) {
            for (int q = 0; q < kMomentFields; ++q) simd::stream_line(mom + q * kLanes, m[q]);
        } else if (l0 == 0 && l1 == W) {
            for (int q = 0; q < kMomentFields; ++q)
                for (int l = 0; l < W; ++l) mom[q * kLanes + l] = m[q][l];
        } else {
            for (int q = 0; q < kMomentFields; ++q)
                for (int l = l0; l < l1; ++l) mom[q * kLanes + l] = m[q][l];
        }
        return bad;
    }

    // The links from closed cells or through wall faces in a SIMD block of the sweep (cells
    // c0.., a junction block too, no pressure-face links), after the plain gather: a lane whose upstream cell in direction i
    // is closed (bit i of lk_.bounce_mask) takes the half-way bounce-back f*_opp(i) of its own
    // cell, and if that cell is a skipped interior one (bit i of lk_.interior_mask) also the
    // moving-wall term of its first sphere, whose momentum goes to cp_.wall; as on the general
    // path (gather, interior_wall_links), lane by lane in vector form. Closed lanes are set to
    // the rest state, so that the block's collision stays finite and counts no bad density
    // there (keep_closed puts their state back before the block is stored).
    void closed_links(const T* src, long c0, T (&f)[Q][kLanes], unsigned closed, unsigned open,
                      std::uint8_t any) {
        if (closed) {
            const T zero[kLanes] = {};
            for (int i = 0; i < Q; ++i) simd::blend_lanes(f[i], zero, closed);
        }
        if (!(any & kSlow)) return;
        unsigned bounce[Q], inner[Q];
        simd::lanes_by_bit<T>(lk_.bounce_mask.data() + c0, bounce);
        simd::lanes_by_bit<T>(lk_.interior_mask.data() + c0, inner);
#pragma GCC unroll 18
        for (int i = 1; i < Q; ++i) {
            const unsigned m = bounce[i] & open;
            if (m) simd::blend_lanes(f[i], src + pop_.at(L::opp(i), c0), m);  // half-way bounce-back
        }
        interior_wall_lanes(f, c0, inner, open);
    }

    // The moving-wall term of the links from skipped interior cells (bit l of inner[i]: lane l's
    // link i), lanes `open` of the block of cells from c0, its momentum into the block's wall record.
    void interior_wall_lanes(T (&f)[Q][kLanes], long c0, unsigned (&inner)[Q], unsigned open) {
        unsigned any_inner = 0;
        for (int i = 1; i < Q; ++i) {
            inner[i] &= open;
            any_inner |= inner[i];
        }
        if (!any_inner) return;
        // Cells with interior links are coupled, and their block has a wall record.
        const long wo = cp_.wall_offset(c0);
        T dP[3][kLanes];
        kernels::moving_wall<T, kLanes>(f, inner, cp_.wall_us.data() + wo, dP);
        // only the block's lanes in this row: the others may be another row's (lanes without a
        // wall entry are written too; they are not read)
        T* wdst = cp_.wall.data() + wo;
        for (int k = 0; k < 3; ++k) simd::store_lanes(wdst + k * kLanes, dP[k], open);
    }

    // The closed lanes of a SIMD block get their state back (rho - 1 in f~_0 from the source
    // array, 0 for the others, see sync_closed), so that the block is stored whole.
    static void keep_closed(const T* src, long c0, T (&f)[Q][kLanes], unsigned closed) {
        simd::blend_lanes(f[0], src + c0, closed);
        const T zero[kLanes] = {};
#pragma GCC unroll 18
        for (int i = 1; i < Q; ++i) simd::blend_lanes(f[i], zero, closed);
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
            const int a = std::max(l0, cx - xb), b = std::min(l1, g_.nx + cx - xb);
            simd::load_lanes(f[i], sp, simd::lane_mask(a, b));
            if (cx != 0) {  // the one cell whose upstream wraps around
                const int l = (cx > 0 ? 0 : g_.nx - 1) - xb;
                if (l >= l0 && l < l1) f[i][l] = src[srow[i] + cx + (cx > 0 ? g_.nx - 1 : 0)];
            }
        }
    }

    // The collision of a SIMD block of cells c0.. (lanes l0..l1 of the row), with the solid
    // term if any of its cells is coupled.
    template <bool Forced, bool Les>
    __attribute__((always_inline)) inline long collide_block(T (&f)[Q][kLanes], long c0, std::uint8_t any, int l0, int l1, T om_p, T om_m,
                              const T (&FL)[3][kLanes], T lo, T hi) {
        if (!(any & kCoupled)) return kernels::collide<T, Forced, kLanes, Les>(f, om_p, om_m, FL, lo, hi, les_);
        const long b = cp_.block_slot[c0 / kLanes];
        // The records of the coupled blocks a thread meets come one after the other in memory;
        // the hardware prefetchers, busy with the 38 population streams, do not fetch them in
        // time, so ask for the record kRecordPrefetchBlocks coupled blocks ahead, all its lines.
        const long ahead = (b + kRecordPrefetchBlocks) * kSolidFields * kLanes;
        if (ahead < long(cp_.solid.size())) {
            const float* pr = cp_.solid.data() + ahead;
#pragma GCC unroll 12
            for (int q = 0; q < kSolidFields; ++q) __builtin_prefetch(pr + q * kLanes, 0, 0);
        }
        return collide_coupled<Forced, kLanes, Les>(f, cp_.solid.data() + b * kSolidFields * kLanes,
                                               cp_.moments.data() + b * kMomentFields * kLanes, l0, l1, om_p, om_m,
                                               FL, lo, hi);
    }

    // Stores a SIMD block: whole lines with streaming stores where the block is full and the
    // arrays are large, the lanes l0..l1 otherwise.
    __attribute__((always_inline)) inline void store_block(T* dst, long c0, const T (&f)[Q][kLanes], int l0, int l1) const {
        if (l0 == 0 && l1 == kLanes && pop_.stream) {
#pragma GCC unroll 19
            for (int i = 0; i < Q; ++i) simd::stream_line(dst + pop_.at(i, c0), f[i]);
        } else {
#pragma GCC unroll 19
            for (int i = 0; i < Q; ++i) simd::store_lanes(dst + pop_.at(i, c0), f[i], simd::lane_mask(l0, l1));
        }
    }

    // The closed links of a junction block (cells c0.., whole), as closed_block sets them; returns
    // its closed lanes. Apart from the sweep's main path, which it would otherwise make larger.
    __attribute__((noinline)) unsigned junction_links(const T* src, long c0, T (&f)[Q][kLanes], std::uint8_t any) {
        unsigned closed = 0;
        for (int l = 0; l < kLanes; ++l) closed |= (lk_.flags[c0 + l] & kClosed) ? 1u << l : 0u;
        closed_links(src, c0, f, closed, simd::lane_mask(0, kLanes) & ~closed, any);
        return closed;
    }

    // A SIMD block (not a junction block, no face links) with closed cells in it or upstream:
    // gathered, given the links from closed cells (closed_links), collided, its closed lanes
    // given their state back (keep_closed) and stored whole. A block of closed cells only is
    // left as it is. Kept apart from the sweep's main path, whose blocks have no such cells.
    template <bool Forced, bool Les>
    __attribute__((noinline)) long closed_block(const T* src, T* dst, long row, int xb, int l0, int l1,
                                                const long (&srow)[Q], std::uint8_t any, T om_p, T om_m,
                                                const T (&FL)[3][kLanes], T lo, T hi) {
        const std::uint8_t* frow = lk_.flags.data() + row;
        unsigned closed = 0;  // lanes of closed cells: not updated
        for (int l = l0; l < l1; ++l) closed |= (frow[xb + l] & kClosed) ? 1u << l : 0u;
        const unsigned open = simd::lane_mask(l0, l1) & ~closed;
        if (!open) return 0;
        T f[Q][kLanes];
        gather_block(src, srow, xb, l0, l1, any, f);
        closed_links(src, row + xb, f, closed, open, any);
        const long bad = collide_block<Forced, Les>(f, row + xb, any, l0, l1, om_p, om_m, FL, lo, hi);
        if (closed) keep_closed(src, row + xb, f, closed);
        store_block(dst, row + xb, f, l0, l1);
        return bad;
    }

    // A SIMD block with cells on a face of the domain (wall or pressure faces): its cells on the
    // face take their links by the general rules, lane by lane (gather), then the block takes the SIMD
    // collision like any other (with the solid term if a lane is coupled). Lanes outside the
    // row hold the rest state and are not stored. Blocks with closed cells, or with moving-wall
    // links from skipped interior cells, keep the per-cell path, as does general_links_only
    // (the reference the tests compare with). With walls across the rows (x), these are the
    // first and last block of every row.
    template <bool Forced, bool Les>
    __attribute__((noinline)) long face_block(const T* src, T* dst, long row, int y, int z, int xb, int l0, int l1,
                                              const long (&srow)[Q], std::uint8_t any, T om_p, T om_m,
                                              const T (&FL)[3][kLanes], T lo, T hi) {
        // the plain gather (in its per-lane form, lanes outside the row zero), then the lanes
        // with links that need a rule taken again by gather
        T f[Q][kLanes];
        gather_block(src, srow, xb, l0, l1, std::uint8_t(any | kWrapX), f);
        if (!lk_.bounce_mask.empty())  // links through walls, or from closed cells
            closed_links(src, row + xb, f, 0u, simd::lane_mask(l0, l1), any);
        const std::uint8_t* frow = lk_.flags.data() + row;
        for (int l = l0; l < l1; ++l) {
            if (!(frow[xb + l] & kFace)) continue;
            T g[Q][1];
            rules_.gather(src, xb + l, y, z, row + xb + l, srow, g);
            for (int i = 0; i < Q; ++i) f[i][l] = g[i][0];
        }
        const long bad = collide_block<Forced, Les>(f, row + xb, any, l0, l1, om_p, om_m, FL, lo, hi);
        store_block(dst, row + xb, f, l0, l1);
        return bad;
    }

    // In a row with closed cells, the lines that closed_block reads beyond the plain gather (the
    // block's own lines, for the bounce-back, and its wall record) are asked for
    // kClosedPrefetchBlocks blocks ahead: the gathers have not brought the own lines in where
    // the upstream rows lie ahead of the sweep.
    void closed_prefetch(const T* src, long row, int xb) const {
        const int xp = xb + kClosedPrefetchBlocks * kLanes;
        if (xp < 0 || xp + kLanes > g_.nx) return;
        const std::uint8_t* frow = lk_.flags.data() + row;
        std::uint8_t ahead = 0;
        for (int l = 0; l < kLanes; ++l) ahead |= frow[xp + l];
        if (!(ahead & (kSlow | kClosed)) || (ahead & kFace)) return;
#pragma GCC unroll 19
        for (int i = 0; i < Q; ++i) __builtin_prefetch(src + pop_.at(i, row + xp), 0, 0);
        // (wall records exist only where coupled cells have closed neighbours)
        const int ws = (ahead & kSlow) && (ahead & kCoupled) ? cp_.wall_slot[(row + xp) / kLanes] : -1;
        if (ws < 0) return;
        const long wo = long(ws) * 3 * kLanes;
        for (int k = 0; k < 3; ++k) {
            __builtin_prefetch(cp_.wall_us.data() + wo + k * kLanes, 0, 0);
            __builtin_prefetch(cp_.wall.data() + wo + k * kLanes, 1, 0);
        }
    }

    // In place (Push): the offsets such that dst[drow[i] + x] is where the population leaving
    // cell (x, y, z) in direction i goes, at(opp(i), x + c_i), with y and z wrapped on periodic
    // axes (clamped entries on the others are never used: such links reach no open cell).
    void row_dests(int y, int z, long (&drow)[Q]) const {
        for (int i = 0; i < Q; ++i) {
            const int yd = g_.wrap(1, y + L::c[i][1]), zd = g_.wrap(2, z + L::c[i][2]);
            drow[i] = pop_.at(L::opp(i), g_.idx(0, yd, zd)) + L::c[i][0];
        }
    }

    // In place (Push): a SIMD block's results f*_i, lanes `open` of the block of cells from
    // row + xb, pushed to their destination cells (drow), or kept at at(i, x) of their own cell
    // where the link reaches no open cell (bit opp(i) of the bounce mask: a closed neighbour or
    // a wall); on a periodic x axis the lane at the row's end whose link wraps goes to the other
    // end of its row.
    void push_store(T* dst, long row, int xb, const long (&drow)[Q], unsigned open, std::uint8_t any,
                    const T (&f)[Q][kLanes]) const {
        unsigned kept[Q] = {};
        if ((any & kSlow) && !lk_.bounce_mask.empty()) {
            unsigned bounce[Q];
            simd::lanes_by_bit<T>(lk_.bounce_mask.data() + row + xb, bounce);
            for (int i = 1; i < Q; ++i) kept[i] = bounce[L::opp(i)] & open;
        }
#pragma GCC unroll 19
        for (int i = 0; i < Q; ++i) {
            unsigned m = open & ~kept[i];
            const int cx = L::c[i][0];
            if (cx != 0 && (any & kWrapX)) {
                const int l = (cx > 0 ? g_.nx - 1 : 0) - xb;
                if (l >= 0 && l < kLanes && ((m >> l) & 1u)) {
                    m &= ~(1u << l);
                    dst[drow[i] - cx + (cx > 0 ? 0 : g_.nx - 1)] = f[i][l];
                }
            }
            simd::store_lanes(dst + drow[i] + xb, f[i], m);
            if (kept[i]) simd::store_lanes(dst + pop_.at(i, row + xb), f[i], kept[i]);
        }
    }

    // In place (Local): a SIMD block's incoming populations from its own places, f_i(x) at
    // at(opp(i), x) (where a link reaches no open cell, the bounce-back is there already), the
    // lanes outside `open` at rest, and the moving-wall term of the links from skipped interior
    // cells, as closed_links gives them.
    void local_gather(const T* src, long c0, unsigned open, std::uint8_t any, T (&f)[Q][kLanes]) {
        // the lines kPrefetchLines blocks ahead are asked for, to be written (as the pull asks
        // for its sources: the hardware prefetchers alone do not keep 19 streams fed)
#pragma GCC unroll 19
        for (int i = 0; i < Q; ++i) {
            const T* sp = src + pop_.at(L::opp(i), c0);
            __builtin_prefetch(sp + kPrefetchLines * kLanes, 1, 0);
            simd::load_lanes(f[i], sp, open);
        }
        if (!(any & kSlow) || lk_.interior_mask.empty()) return;
        unsigned inner[Q];
        simd::lanes_by_bit<T>(lk_.interior_mask.data() + c0, inner);
        interior_wall_lanes(f, c0, inner, open);
    }

    // One sweep (P, see Pass): from pop_.a into pop_.b (Pull), or in place in pop_.a. Returns the
    // number of cells whose density left the allowed range or became non-finite (the comparison
    // is false for NaN).
    template <bool Forced, bool Les, Pass P = Pass::Pull>
    long run() {
        const T* src = pop_.a.data();
        T* dst = P == Pass::Pull ? pop_.b.data() : pop_.a.data();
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
        for (int z = 0; z < g_.nz; ++z)
            for (int y = 0; y < g_.ny; ++y) {
                const long row = g_.idx(0, y, z);
                long srow[Q], drow[Q];
                if constexpr (P != Pass::Local) rules_.row_sources(y, z, srow);
                if constexpr (P == Pass::Push) row_dests(y, z, drow);
                // rows with closed cells or their neighbours (only lattices with closed cells
                // have link masks): their blocks ask for what closed_block reads ahead
                bool row_closed = false;
                if (P == Pass::Pull && !lk_.bounce_mask.empty()) {
                    std::uint8_t a = 0;
                    for (int x = 0; x < g_.nx; ++x) a |= lk_.flags[row + x];
                    row_closed = (a & (kSlow | kClosed)) != 0;
                }
                auto update = [&](int x) {
                    const long c = row + x;
                    const std::uint8_t fl = lk_.flags[c];
                    if (fl & kClosed) return;
                    T f[Q][1];
                    std::uint32_t inner = 0;
                    if (P != Pass::Pull && (fl & kFace)) {
                        // the general rules were taken before the sweep (FaceInflow)
                        const long k = faces_->slot[c];
                        for (int i = 0; i < Q; ++i) f[i][0] = faces_->f[k * Q + i];
                        inner = faces_->inner[k];
                    } else if constexpr (P == Pass::Local) {
                        for (int i = 0; i < Q; ++i) f[i][0] = src[pop_.at(L::opp(i), c)];
                        if (!lk_.interior_mask.empty()) inner = lk_.interior_mask[c];
                    } else {
                        rules_.gather(src, x, y, z, c, srow, f, &inner);
                    }
                    if (fl & kCoupled) {
                        // only a cell with links from skipped interior cells has a wall record
                        const long wo = cp_.wall_links && lk_.has_interior_links(c) ? cp_.wall_offset(c) : -1;
                        T dP_wall[3][1] = {{T(0)}, {T(0)}, {T(0)}};
                        if (wo >= 0) interior_wall_links(f, inner, cp_.wall_us.data() + wo, dP_wall);
                        bad += collide_coupled<Forced, 1, Les>(f, cp_.solid_record(c), cp_.moments.data() + cp_.record_offset(c, kMomentFields),
                                                          0, 1, om_p, om_m, F1, lo, hi);
                        if (wo >= 0)
                            for (int k = 0; k < 3; ++k) cp_.wall[wo + k * kLanes] = dP_wall[k][0];
                    } else {
                        bad += kernels::collide<T, Forced, 1, Les>(f, om_p, om_m, F1, lo, hi, les_);
                    }
                    if constexpr (P == Pass::Push) {
                        for (int i = 0; i < Q; ++i) {
                            const long d = rules_.out_dest(c, i, x, y, z);
                            dst[d >= 0 ? pop_.at(L::opp(i), d) : pop_.at(i, c)] = f[i][0];
                        }
                    } else {
                        for (int i = 0; i < Q; ++i) dst[pop_.at(i, c)] = f[i][0];
                    }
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
                // and the next row starts after it (two-array pull only). In place, the cells
                // with a pressure-face link take their links from FaceInflow, cell by cell.
                const std::uint8_t* frow = lk_.flags.data() + row;
                const int head = int((kLanes - row % kLanes) % kLanes);
                const long rix = y + long(g_.ny) * z;  // row index
                const bool skip_head = P == Pass::Pull && head > 0 && rix > 0 && junction_block(row - (kLanes - head));
                // (rows of at least a block: the block then ends in the next row)
                const bool tail_split = P == Pass::Pull && (row + g_.nx) % kLanes != 0 && rix + 1 < long(g_.ny) * g_.nz &&
                                        g_.nx >= kLanes;
                const std::uint8_t tail_any = tail_split ? any_flag(row + g_.nx - (row + g_.nx) % kLanes) : 0;
                const bool join_tail = tail_split && junction_flags(tail_any);
                for (int xb = head > 0 ? (skip_head ? head : head - kLanes) : 0; xb < g_.nx; xb += kLanes) {
                    const bool junction = join_tail && xb + kLanes > g_.nx;
                    const int l0 = junction ? 0 : std::max(0, -xb);
                    const int l1 = junction ? kLanes : std::min(kLanes, g_.nx - xb);
                    std::uint8_t any = junction ? tail_any : 0;  // (the junction's flags are known)
                    if (!junction)
                        for (int l = l0; l < l1; ++l) any |= frow[xb + l];
                    if constexpr (P != Pass::Pull) {
                        if (any & kFace) {
                            for (int l = l0; l < l1; ++l) update(xb + l);
                            continue;
                        }
                        unsigned closed = 0;  // lanes of closed cells: not updated
                        if (any & kClosed)
                            for (int l = l0; l < l1; ++l) closed |= (frow[xb + l] & kClosed) ? 1u << l : 0u;
                        const unsigned open = simd::lane_mask(l0, l1) & ~closed;
                        if (!open) continue;
                        T f[Q][kLanes];
                        if constexpr (P == Pass::Local) {
                            local_gather(src, row + xb, open, any, f);
                        } else {
                            gather_block(src, srow, xb, l0, l1, any, f);
                            if (any & (kSlow | kClosed)) closed_links(src, row + xb, f, closed, open, any);
                        }
                        bad += collide_block<Forced, Les>(f, row + xb, any, l0, l1, om_p, om_m, FL, lo, hi);
                        if constexpr (P == Pass::Local) {
#pragma GCC unroll 19
                            for (int i = 0; i < Q; ++i) simd::store_lanes(dst + pop_.at(i, row + xb), f[i], open);
                        } else {
                            push_store(dst, row, xb, drow, open, any, f);
                        }
                        continue;
                    }
                    if (row_closed) closed_prefetch(src, row, xb);
                    // (a block with closed cells, or one whose coupled cells have moving-wall links)
                    const bool per_cell_faces =
                        cfg_.sweep.general_links_only || (any & kClosed) || (cp_.wall_links && (any & kCoupled));
                    if (any & kFace) {
                        // the source lines ahead are asked for here too, so that the blocks
                        // after cells on the per-cell path do not wait on them
#pragma GCC unroll 19
                        for (int i = 0; i < Q; ++i)
                            __builtin_prefetch(src + srow[i] + xb + kPrefetchLines * kLanes, 0, 0);
                        if (per_cell_faces)
                            for (int l = l0; l < l1; ++l) update(xb + l);
                        else
                            bad += face_block<Forced, Les>(src, dst, row, y, z, xb, l0, l1, srow, any, om_p, om_m, FL, lo, hi);
                        continue;
                    }
                    if (!junction && (any & (kSlow | kClosed))) {  // closed cells in the block or upstream
                        bad += closed_block<Forced, Les>(src, dst, row, xb, l0, l1, srow, any, om_p, om_m, FL, lo, hi);
                        continue;
                    }
                    T f[Q][kLanes];
                    if (junction) {
                        // lanes [0, k) are x = xb.. of this row, lanes [k, kLanes) x = 0.. of the
                        // next; a link wraps around periodic x at x = nx - 1 (c_x < 0) and at
                        // x = 0 of the next row (c_x > 0), reading the other end of its row
                        const int k = g_.nx - xb;
                        long snext[Q];
                        rules_.row_sources(y + 1 < g_.ny ? y + 1 : 0, y + 1 < g_.ny ? z : z + 1, snext);
#pragma GCC unroll 19
                        for (int i = 0; i < Q; ++i) {
                            const int cx = L::c[i][0];
                            const T* pa = src + srow[i] + xb;
                            const T* pb = src + snext[i] - k;
                            unsigned ma = simd::lane_mask(0, k), mb = simd::lane_mask(k, kLanes), mw = 0;
                            const T* pw = pa;
                            if (cx < 0) {
                                ma &= ~(1u << (k - 1));
                                mw = 1u << (k - 1);
                                pw = pa - g_.nx;
                            } else if (cx > 0) {
                                mb &= ~(1u << k);
                                mw = 1u << k;
                                pw = pb + g_.nx;
                            }
                            simd::load_lanes3(f[i], pa, ma, pb, mb, pw, mw);
                        }
                    } else {
                        gather_block(src, srow, xb, l0, l1, any, f);
                    }
                    // a junction block with closed cells in it or upstream (walls across the rows:
                    // the two cells next to the x faces) takes them as closed_block does
                    const unsigned closed = junction && (any & (kSlow | kClosed)) ? junction_links(src, row + xb, f, any) : 0u;
                    bad += collide_block<Forced, Les>(f, row + xb, any, l0, l1, om_p, om_m, FL, lo, hi);
                    if (closed) keep_closed(src, row + xb, f, closed);
                    store_block(dst, row + xb, f, l0, l1);
                }
            }
        simd::fence_streams();
        }
        return bad;
    }
};

}  // namespace lbm
