// The populations, structure of arrays, direction-major, shifted by their rest weight
// (f~ = f - w); at(i, c) is the one place that knows the layout. Two ways to stream
// (SweepOptions::in_place):
//  - two arrays (the two-lattice pull scheme, see lattice.hpp): a holds the post-collision
//    populations of the last step, a[at(i, x)] = f*_i(x), the sweep pulls from a into b;
//  - one array a, streamed in place (the AA pattern: each cell reads and writes the same 19
//    places). In the canonical form (shifted = false) a holds f*_i(x) at at(i, x), as in the
//    two-array scheme; a step from it pulls f_i(x) = f*_i(x - c_i) and pushes its result
//    f*_i(x) to at(opp(i), x + c_i), the pushed form (shifted = true), where a link that
//    does not reach an open cell (a closed cell, a wall or a pressure face beyond it) keeps
//    f*_i(x) at at(i, x) of its own cell; a step from the pushed form reads f_i(x) at
//    at(opp(i), x) (the bounce-back of such a link comes out of it by itself) and writes
//    f*_i(x) to at(i, x), the canonical form again. Only the sweep and the lattice's
//    accessors of the pushed form (lattice.cpp) know it: everything else reads and writes the
//    canonical form.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "detail/memory.hpp"
#include "kernels/equilibrium.hpp"
#include "lbm/d3q19.hpp"

namespace lbm {

template <class T>
struct Populations {
    using L = D3Q19;
    static constexpr int Q = L::Q;

    long stride = 1;  // distance between two directions' arrays, see padded_stride
    // a: the state after the last step; b: the next (two arrays; empty in place)
    std::vector<T, detail::LineAligned<T>> a, b;
    bool stream = false;    // full SIMD blocks are written with streaming stores (large lattices)
    bool in_place = false;  // one array, streamed in place
    bool shifted = false;   // in place: a holds the pushed form (see above)

    // Room for n cells, all populations zero (rest at density 1), in two arrays or one
    // (in_place). streaming_stores: -1 when the two arrays are larger than the last-level
    // cache (they then leave the caches between sweeps, and a store need not read the line
    // first), 0 never, 1 always; in place every line a step writes it has read, and no
    // streaming stores are used. Throws bad_alloc.
    void allocate(long n, int streaming_stores, bool one_array) {
        stride = padded_stride(n);
        in_place = one_array;
        shifted = false;
        a.assign(static_cast<size_t>(Q) * stride, T(0));
        if (in_place)
            b.clear();
        else
            b.assign(static_cast<size_t>(Q) * stride, T(0));
        stream = !in_place && (streaming_stores == 1 ||
                               (streaming_stores == -1 &&
                                double(2 * Q) * double(stride) * sizeof(T) > double(detail::last_level_cache_bytes())));
    }
    // The arrays' bytes (of the population arrays only).
    double bytes() const { return double(a.size() + b.size()) * sizeof(T); }

    long at(int i, long c) const { return i * stride + c; }

    // Each direction's array starts 320 bytes past a multiple of 4 KiB from the previous one, so
    // that the 19 + 19 streams of a sweep do not compete for the same cache sets (with a cell
    // count near a power of two they would all alias).
    static long padded_stride(long n) {
        const long page = 4096 / long(sizeof(T)), shift = 320 / long(sizeof(T));
        return ((n + page - 1) / page) * page + shift;
    }

    // The state of cell c (in a) set to the equilibrium of density r and velocity u (Eq. 3).
    void set_equilibrium(long c, double r, const double (&u)[3]) {
        const double usq = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        for (int i = 0; i < Q; ++i) {
            const double cu = L::c[i][0] * u[0] + L::c[i][1] * u[1] + L::c[i][2] * u[2];
            a[at(i, c)] = static_cast<T>(kernels::shifted_equilibrium(L::w[i], r - 1.0, r, cu, usq));
        }
    }

    // m[0] = rho - 1, m[1..3] = u of the stored (post-collision) state of cell c, in the canonical
    // form (the lattice reads the pushed form through its own accessor): rho u is
    // sum c f~* - F/2 with Guo's forcing F (body_force), which adds F to the momentum in the
    // collision.
    void stored_moments(long c, const std::array<double, 3>& body_force, double (&m)[4]) const {
        double drho = 0, j[3] = {0, 0, 0};
        for (int i = 0; i < Q; ++i) {
            const double v = double(a[at(i, c)]);
            drho += v;
            for (int k = 0; k < 3; ++k) j[k] += L::c[i][k] * v;
        }
        m[0] = drho;
        for (int k = 0; k < 3; ++k) m[1 + k] = (j[k] - 0.5 * body_force[k]) / (1.0 + drho);
    }

    // A closed cell keeps only its density, as f~_0 = rho - 1, f~_i = 0 for i > 0, in both
    // arrays: the sweep can then write a SIMD block with closed lanes whole or leave the cell
    // alone. This puts cell c's state in that form (its density unchanged; a second call
    // changes nothing).
    // rho - 1 that closed cell c keeps (the state sync_cell puts it in)
    double closed_drho(long c) const { return double(a[at(0, c)]); }

    void sync_cell(long c) {
        double drho = 0.0;
        for (int i = 0; i < Q; ++i) drho += double(a[at(i, c)]);
        for (int i = 0; i < Q; ++i) a[at(i, c)] = i == 0 ? T(drho) : T(0);
        if (!in_place)
            for (int i = 0; i < Q; ++i) b[at(i, c)] = a[at(i, c)];
    }
};

}  // namespace lbm
