// The records of the partially saturated cells: per SIMD block, the per-cell sums over the
// covering spheres that the coupled collision reads (paper Eqs. 8-10, see kernels/collide_psc.hpp),
// and the entries of the force reduction.
#pragma once

#include <algorithm>
#include <climits>
#include <string>

#include "detail/simd.hpp"
#include "detail/threads.hpp"
#include "lbm/errors.hpp"
#include "lbm/psc.hpp"
#include "psc/coupling.hpp"

namespace lbm {

// The per-cell sums over the covering spheres that the solid term needs (SolidTerm), and
// the force scale (1 - eps) / (1 - B), one record per coupled cell. The fluid collision
// enters with weight (1 - B), so with the scale the cell's fluid receives (1 - eps) F
// whatever the weighting (for NT the factor is ((1 - eps) + (tau - 1/2)) / (1 + (tau - 1/2));
// 1 for linear weighting). Also the force reduction's entries (force_shares).
//
// Records are kept per SIMD block of the sweep (kLanes cells from a multiple of kLanes) that
// holds a coupled cell, numbered in cell order (block_slot): block b's field q for lane l
// is solid[(b * kSolidFields + q) * kLanes + l], and its moments are laid out the same way
// in moments. A block's records are thus whole vectors, loaded without gathers; lanes
// without spheres hold B = 0 and force scale 1 (the plain fluid collision).
// The force scale (1 - eps) / (1 - B) of a coupled cell, in the closed form of the weighting
// where B is the weighting's own (for NT ((1 - eps) + t) / (1 + t), t = tau - 1/2; 1 for the
// linear weighting): continuous as eps reaches 1, where the quotient is 0 / 0 (a cell whose
// float eps rounds to 1 would otherwise take another scale than its neighbour at 1 - 6e-8,
// and the drag would jump with the radius). Cells whose B the overlap cap lowered take the
// quotient, 1 - B >= 1 - cap > 0 there.
inline double force_scale(const CoupledCell& cc, const LatticeConfig& cfg) {
    const double eps = double(cc.eps), B = double(cc.B);
    const double own = cfg.weighting == Weighting::Linear ? 1.0 : ((1.0 - eps) + (cfg.tau - 0.5)) / (cfg.tau + 0.5);
    const double own_B = weighting(cfg.weighting, eps, cfg.tau);
    if (B < own_B - 1e-6 && B < 1.0) return (1.0 - eps) / (1.0 - B);
    return own;
}

template <class T>
void Coupling<T>::solid_sums(const ParticleSet& p, const LatticeConfig& cfg, const Grid& g, const CellLinks& links,
                         bool stream) {
    const long nc = static_cast<long>(coupled.size());
    if (coupled.size() > size_t(INT_MAX))
        throw ConfigError("particles: " + std::to_string(nc) + " coupled cells, more than the " +
                          std::to_string(INT_MAX) + " the force reduction can index");
    // The blocks holding a coupled cell, numbered in cell order, and the coupled cells of
    // each (cc_first[b] .. cc_first[b + 1] of coupled, which is in cell order; flagged solid
    // cells in that range take no part).
    block_slot.resize(static_cast<size_t>((g.n + kLanes - 1) / kLanes));  // every entry is set below
    // The force reduction's entries: one per sphere of each updated coupled cell (skipped
    // interior cells and flagged solid cells take no part), in cell order; and one per
    // cell with links from skipped interior cells (has_interior_links), which give its
    // first sphere a moving-wall momentum. Counted per block, then placed.
    const auto updated = [&](const CoupledCell& cc) {
        return (links.flags[cc.cell] & kCoupled) && !(links.flags[cc.cell] & kClosed);
    };
    // Only links from skipped interior cells carry a moving wall: without such cells (interior
    // cells updated, the engine's default), the cells next to walls or flagged solids need
    // no wall entries.
    wall_links = !interior_cells.empty();
    // The blocks are found from the slot map (slot >= 0: a coupled cell flagged kCoupled), in
    // parallel by part of the blocks: those of each part that hold such a cell are counted,
    // then numbered from the part's first number, with their entries counted. A block's
    // coupled cells start at its first such cell (the flagged solid cells before it, in the
    // previous block's range, take no part); without closed cells in the block, its shares
    // are those from its first to its last coupled cell. Where every coupled cell is updated
    // and none has a wall entry (no interior cells skipped, no flagged solid cell covered),
    // each share has its force entry, at its own index: nothing to count.
    const long n_blocks = static_cast<long>(block_slot.size());
    const auto first_last = [&](long k, long& s0, long& s1, long& n) {
        s0 = -1;
        s1 = -1;
        for (long c = k * kLanes, e = std::min(g.n, c + kLanes); c < e; ++c)
            if (slot[size_t(c)] >= 0) {
                if (s0 < 0) s0 = slot[size_t(c)];
                s1 = slot[size_t(c)];
                ++n;
            }
        return s0 >= 0;
    };
    // (parts taken as they come: a thread that the system holds back delays no other)
    const int parts = 16 * detail::max_threads();
    std::vector<long> part_first(static_cast<size_t>(parts) + 1, 0);
    const auto part_lo = [&](int t) { return long(double(n_blocks) * t / parts); };
    long n_updated = 0;  // coupled cells in the slot map
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : n_updated)
    for (int t = 0; t < parts; ++t) {
        long n = 0, s0, s1;
        for (long k = part_lo(t); k < part_lo(t + 1); ++k) n += first_last(k, s0, s1, n_updated);
        part_first[size_t(t + 1)] = n;
    }
    for (int t = 0; t < parts; ++t) part_first[size_t(t + 1)] += part_first[size_t(t)];
    const long nb = part_first[size_t(parts)];
    const bool dense = !wall_links && n_updated == nc;
    std::vector<long>&cc_first = block_cc, &block_id = block_ids, &n_share = block_shares, &n_wall = block_walls;
    cc_first.resize(static_cast<size_t>(nb) + 1);
    block_id.resize(static_cast<size_t>(nb));
    n_share.resize(static_cast<size_t>(nb) + 1);
    n_wall.resize(n_share.size());
    cc_first[size_t(nb)] = nc;
    n_share[0] = n_wall[0] = 0;
#pragma omp parallel for schedule(dynamic, 1)
    for (int t = 0; t < parts; ++t) {
        long b = part_first[size_t(t)], s0, s1, n = 0;
        for (long k = part_lo(t); k < part_lo(t + 1); ++k) {
            if (!first_last(k, s0, s1, n)) {
                block_slot[size_t(k)] = -1;
                continue;
            }
            block_slot[size_t(k)] = int(b);
            cc_first[size_t(b)] = s0;
            block_id[size_t(b)] = k;
            if (dense) {
                ++b;
                continue;
            }
            bool closed = wall_links;
            for (long c = k * kLanes, e = std::min(g.n, c + kLanes); c < e; ++c) closed = closed || (links.flags[c] & kClosed);
            n_share[size_t(b + 1)] = 0;
            n_wall[size_t(b + 1)] = 0;
            if (!closed) {
                n_share[size_t(b + 1)] = coupled[s1].first + coupled[s1].count - coupled[s0].first;
            } else {
                for (long q = s0; q <= s1; ++q) {
                    const CoupledCell& cc = coupled[q];
                    if (!updated(cc) || cc.count == 0) continue;
                    n_share[size_t(b + 1)] += cc.count;
                    n_wall[size_t(b + 1)] += wall_links && links.has_interior_links(cc.cell);
                }
            }
            ++b;
        }
    }
    if (size_t(kMomentFields * kLanes) * size_t(nb) > size_t(INT_MAX))
        throw ConfigError("particles: " + std::to_string(nb) + " blocks of coupled cells, more than the " +
                          std::to_string(INT_MAX / (kMomentFields * kLanes)) + " the force reduction can index");
    // Each block's records are set below, lanes without spheres to B = 0 and force scale 1.
    // The moments and wall are written by the sweep before they are read: they only grow.
    detail::resize_with_headroom(solid, static_cast<size_t>(kSolidFields * kLanes * nb));
    const size_t n_mom = static_cast<size_t>(kMomentFields * kLanes * nb);
    if (moments.size() < n_mom) detail::resize_with_headroom(moments, n_mom);
    // Like the populations, moments that do not stay in the caches until the force
    // reduction reads them are written with streaming stores.
    stream_moments = stream && double(n_mom * sizeof(T)) > 0.5 * double(detail::last_level_cache_bytes());
    // The blocks holding such a cell get a wall record (wall_slot, in block order): per
    // such cell, its first sphere's u_s (wall_us) and its moving-wall momentum (wall,
    // written by the sweep before it is read: it only grows).
    wall_slot.assign(block_slot.size(), -1);
    long nwb = 0;
    if (!dense)
        for (long b = 0; b < nb; ++b) {
            if (n_wall[b + 1] > 0) wall_slot[block_id[b]] = int(nwb++);
            n_share[b + 1] += n_share[b];
            n_wall[b + 1] += n_wall[b];
        }
    wall_us.resize(static_cast<size_t>(3 * kLanes * nwb));
    if (wall.size() < wall_us.size()) wall.resize(wall_us.size());
    detail::resize_with_headroom(force_shares, dense ? shares.size() : static_cast<size_t>(n_share[nb]));
    wall_shares.resize(dense ? 0 : static_cast<size_t>(n_wall[nb]));
    const bool spin = cfg.link_velocity;
#pragma omp parallel
    {
#pragma omp for schedule(dynamic, 256) nowait
    for (long b = 0; b < nb; ++b) {
        // the block's records are made here, then written out whole (with streaming stores
        // on large lattices: the old records need not be read first)
        alignas(64) float rec[kSolidFields * kLanes];
        std::fill(rec, rec + kSolidFields * kLanes, 0.0f);
        std::fill(rec + kLanes, rec + 2 * kLanes, 1.0f);
        long ks = dense ? long(coupled[cc_first[b]].first) : n_share[b], kw = dense ? 0 : n_wall[b];
        for (long c = cc_first[b]; c < cc_first[b + 1]; ++c) {
            const CoupledCell& cc = coupled[c];
            const std::uint8_t fl = links.flags[cc.cell];
            if (!(fl & kCoupled)) continue;  // a flagged solid cell
            // entries for the force reduction: updated cells only (not skipped interior ones)
            const bool entries = !(fl & kClosed) && cc.count > 0;
            if (entries && wall_links && links.has_interior_links(cc.cell)) {
                const Share& sh = shares[cc.first];
                const long wo = wall_offset(cc.cell);
                wall_shares[kw++] = {int(wo), sphere_rank[size_t(sh.pid)], {sh.r[0], sh.r[1], sh.r[2]}};
                for (int q = 0; q < 3; ++q) wall_us[size_t(wo + q * kLanes)] = sh.us[q];
            }
            const int mom = entries ? int(record_offset(cc.cell, kMomentFields)) : 0;
            double acc[kSolidFields] = {};
            acc[0] = double(cc.B);
            acc[1] = force_scale(cc, cfg);
            for (int q = 0; q < cc.count; ++q) {
                const Share& sh = shares[cc.first + q];
                const double bs = sh.Bs;
                const double ux = sh.us[0], uy = sh.us[1], uz = sh.us[2];
                double ax = 0, ay = 0, az = 0, wx = 0, wy = 0, wz = 0;
                if (spin) {
                    const double* om = &p.omega[3 * sh.pid];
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
                    ForceShare& fs = force_shares[ks++];
                    fs.mom = mom;
                    fs.rank = sphere_rank[size_t(sh.pid)];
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
        float* const dst = solid.data() + b * kSolidFields * kLanes;
        if (stream) {
            for (int q = 0; q < kSolidFields * kLanes; q += 16) simd::stream_line(dst + q, rec + q);
        } else {
            std::copy(rec, rec + kSolidFields * kLanes, dst);
        }
    }
    simd::fence_streams();
    }
    plane_entries(g, links, dense);
}

}  // namespace lbm
