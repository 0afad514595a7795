// The lattice's cells: index of (x, y, z) with x fastest, its decoding, and the step to a
// neighbour with the wrap of the coordinates (the one place for both).
#pragma once

#include <array>
#include <string>

#include "lbm/d3q19.hpp"

namespace lbm {

struct Grid {
    int nx = 1, ny = 1, nz = 1;
    long n = 1;  // cells

    Grid() = default;
    explicit Grid(const std::array<int, 3>& shape)
        : nx(shape[0]), ny(shape[1]), nz(shape[2]), n(long(shape[0]) * shape[1] * shape[2]) {}

    int size(int k) const { return k == 0 ? nx : (k == 1 ? ny : nz); }
    long idx(int x, int y, int z) const { return x + long(nx) * (y + long(ny) * z); }
    void decode(long c, int (&p)[3]) const {
        p[0] = int(c % nx);
        p[1] = int((c / nx) % ny);
        p[2] = int(c / (long(nx) * ny));
    }
    // Coordinate v of axis k, at most one cell outside the lattice, wrapped into it.
    int wrap(int k, int v) const {
        const int m = size(k);
        return v < 0 ? v + m : (v >= m ? v - m : v);
    }
    // The neighbour q = p + sign c_i of cell p, every coordinate wrapped into the lattice;
    // bit k of the result is set where the step crosses a face of axis k.
    unsigned neighbour(const int (&p)[3], int i, int sign, int (&q)[3]) const {
        unsigned crossed = 0;
        for (int k = 0; k < 3; ++k) {
            const int v = p[k] + sign * D3Q19::c[i][k];
            if (v < 0 || v >= size(k)) crossed |= 1u << k;
            q[k] = wrap(k, v);
        }
        return crossed;
    }
    std::string cell_name(long c) const {
        int p[3];
        decode(c, p);
        return "(" + std::to_string(p[0]) + ", " + std::to_string(p[1]) + ", " + std::to_string(p[2]) + ")";
    }
};

}  // namespace lbm
