// The general link rules of a cell (the pull of its 19 populations with periodic wrap,
// half-way bounce-back from closed cells and wall faces, and the pressure faces), and the
// per-row source offsets of the cells that need no rule. The sweep takes them for the cells a
// SIMD block cannot take whole; general_links_only takes them for every cell (the tests'
// reference).
//
// Pressure faces: the upstream cell of a link through the face is a ghost cell extrapolated from
// the boundary cell m next to it (non-equilibrium extrapolation, Guo, Zheng & Shi 2002, Chin.
// Phys. 11, 366): f_i(x) = f*_i(m) + f^eq_i(rho_g, u_m) - f^eq_i(rho_m, u_m), rho_g = 2 rho_w - rho_m,
// so that the density rho_w holds at the half-way face.
#pragma once

#include <cstdint>

#include "boundary/links.hpp"
#include "grid.hpp"
#include "kernels/equilibrium.hpp"
#include "lbm/config.hpp"
#include "storage.hpp"

namespace lbm {

template <class T>
struct LinkRules {
    using L = D3Q19;
    static constexpr int Q = L::Q;
    const LatticeConfig& cfg_;
    const Grid g_;
    const Populations<T>& pop_;
    const CellLinks& lk_;

    // Offsets such that src[srow[i] + x] is the upstream population f_i of cell (x, y, z) for a
    // cell on the fast path (y and z wrapped on periodic axes, clamped otherwise: the clamped
    // entries are never used because such cells take the general path).
    void row_sources(int y, int z, long (&srow)[Q]) const {
        for (int i = 0; i < Q; ++i) {
            int ys = y - L::c[i][1], zs = z - L::c[i][2];
            ys = g_.wrap(1, ys);
            zs = g_.wrap(2, zs);
            srow[i] = pop_.at(i, g_.idx(0, ys, zs)) - L::c[i][0];
        }
    }

    // Pulls the 19 incoming populations of cell c = (x, y, z) from src, applying the link rules.
    // Links bounced back from skipped interior cells are marked in *interior_links (bit i).
    inline void gather(const T* src, int x, int y, int z, long c, const long (&srow)[Q],
                       T (&fl)[Q][1], std::uint32_t* interior_links = nullptr) const {
        T* f = &fl[0][0] - 0;  // one lane: f[i] is fl[i][0]
        static_assert(sizeof(fl) == Q * sizeof(T), "one lane per population");
        if (!(lk_.flags[c] & (kSlow | kWrapX))) {
#pragma GCC unroll 19
            for (int i = 0; i < Q; ++i) f[i] = src[srow[i] + x];
            return;
        }
        if (!(lk_.flags[c] & kFace)) {
            // the upstream x wraps around (kWrapX) and/or the upstream cell is closed or beyond a
            // wall face: bit i of lk_.bounce_mask (kSlow without kFace; the masks exist whenever a
            // lattice has closed cells or walls, see classify_cell)
            f[0] = src[c];
            const std::uint32_t bounced = lk_.bounce_mask.empty() ? 0u : lk_.bounce_mask[c];
            if (interior_links && bounced) *interior_links |= lk_.interior_mask[c];
#pragma GCC unroll 18
            for (int i = 1; i < Q; ++i) {
                if ((bounced >> i) & 1u) {
                    f[i] = src[pop_.at(L::opp(i), c)];  // half-way bounce-back
                    continue;
                }
                const int cx = L::c[i][0];
                int xs = x - cx;
                xs = g_.wrap(0, xs);
                f[i] = src[srow[i] + cx + xs];
            }
            return;
        }
        face_gather([&](int q, long cell) { return src[pop_.at(q, cell)]; }, x, y, z, c, fl, interior_links);
    }

    // The pull of a cell with a link through a pressure face (kFace), the incoming populations
    // by the general rules from the post-collision populations post(q, cell) = f*_q(cell) of the
    // last step, wherever they are stored (the canonical form, or the pushed form of in-place
    // streaming). Links bounced back from skipped interior cells are marked in *interior_links.
    template <class Post>
    inline void face_gather(Post&& post, int x, int y, int z, long c, T (&fl)[Q][1],
                            std::uint32_t* interior_links) const {
        T* f = &fl[0][0];
        f[0] = post(0, c);
        const int pos[3] = {x, y, z};
        const T rho_w_face[2] = {T(cfg_.rho_low), T(cfg_.rho_high)};
        for (int i = 1; i < Q; ++i) {
            int s[3];
            const unsigned crossed = g_.neighbour(pos, i, -1, s);
            bool wall = false;
            int pface = -1, pface_axis = 0;
            for (int k = 0; k < 3; ++k) {
                if (!((crossed >> k) & 1u) || cfg_.boundary[k] == Boundary::Periodic) continue;
                if (cfg_.boundary[k] == Boundary::Wall) {
                    wall = true;
                } else {
                    pface = pos[k] - L::c[i][k] < 0 ? 0 : 1;
                    pface_axis = k;
                }
            }
            const int o = L::opp(i);
            if (!wall && pface < 0) {
                const long sc = g_.idx(s[0], s[1], s[2]);
                if (!(lk_.flags[sc] & kClosed)) {
                    f[i] = post(i, sc);
                    continue;
                }
                if (interior_links && (lk_.flags[sc] & kInterior)) *interior_links |= 1u << i;
                wall = true;
            }
            if (wall) {
                f[i] = post(o, c);  // half-way bounce-back
                continue;
            }
            // Pressure face: the upstream cell is a ghost one cell outside, extrapolated from the
            // boundary cell m next to it along the flow axis (non-equilibrium extrapolation, Guo,
            // Zheng & Shi 2002): f_g = f*(m) + feq(rho_g, u_m) - feq(rho_m, u_m), with the ghost
            // density rho_g = 2 rho_w - rho_m so that rho_w holds at the half-way face.
            s[pface_axis] = pface == 0 ? 0 : g_.size(pface_axis) - 1;
            const long m = g_.idx(s[0], s[1], s[2]);
            if (lk_.flags[m] & kClosed) {
                f[i] = post(o, c);  // the ghost behind a solid cell is solid
                continue;
            }
            T drho = 0, j[3] = {0, 0, 0};
            for (int q = 0; q < Q; ++q) {
                const T v = post(q, m);
                drho += v;
                for (int k = 0; k < 3; ++k) j[k] += T(L::c[q][k]) * v;
            }
            const T rho_m = T(1) + drho;
            T um[3];
            for (int k = 0; k < 3; ++k) um[k] = (j[k] - T(0.5) * T(cfg_.body_force[k])) / rho_m;
            const T cu = T(L::c[i][0]) * um[0] + T(L::c[i][1]) * um[1] + T(L::c[i][2]) * um[2];
            const T usq = um[0] * um[0] + um[1] * um[1] + um[2] * um[2];
            const T rw = rho_w_face[pface];
            f[i] = post(i, m) + kernels::equilibrium_density_change(T(2) * (rw - rho_m), T(L::w[i]), cu, usq);
        }
    }

    // The cell that the population leaving cell c in direction i reaches (its coordinates
    // wrapped on periodic axes), or -1 where it reaches no open cell: c or its neighbour is
    // closed, or the link crosses a wall or a pressure face (in-place streaming keeps such a
    // population in its own cell, see storage.hpp). x, y, z: the coordinates of c.
    inline long out_dest(long c, int i, int x, int y, int z) const {
        const std::uint8_t fl = lk_.flags[c];
        if (fl & kClosed) return -1;
        if (!(fl & kFace) && !lk_.bounce_mask.empty() && ((lk_.bounce_mask[c] >> L::opp(i)) & 1u)) return -1;
        const int pos[3] = {x, y, z};
        int q[3];
        const unsigned crossed = g_.neighbour(pos, i, 1, q);
        for (int k = 0; k < 3; ++k)
            if (((crossed >> k) & 1u) && cfg_.boundary[k] != Boundary::Periodic) return -1;
        const long d = g_.idx(q[0], q[1], q[2]);
        return (lk_.flags[d] & kClosed) ? -1 : d;
    }
};

}  // namespace lbm
