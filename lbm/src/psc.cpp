// Geometry of the partially saturated cells: solid fractions and the coupled-cell table.
#include "lbm/psc.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <string>

#include "lbm/errors.hpp"
#include "lbm/format.hpp"
#include "detail/memory.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace lbm {

namespace {

// weighting, inlined into the table build.
inline double weight_of(Weighting w, double eps, double tau) {
    if (w == Weighting::Linear) return eps;
    const double t = tau - 0.5;
    return eps * t / ((1.0 - eps) + t);
}

}  // namespace

double weighting(Weighting w, double eps, double tau) { return weight_of(w, eps, tau); }

namespace {

// cell_solid_fraction, inlined into the table build.
inline double plane_fraction(double d, const double (&n)[3], double r) {
    constexpr double half_diag = 0.8660254037844386;  // sqrt(3)/2
    // Curvature correction: for r >= 1 the tangent plane is moved inwards by 1/(12 r), which
    // removes the leading-order excess 1/(4 r^2) of summed plane fractions over the sphere.
    const double dc = r >= 1.0 ? d + 1.0 / (12.0 * r) : d;
    if (d <= -half_diag) return 1.0;
    if (dc >= half_diag) return 0.0;
    // Volume of {y in [0,1]^3 : a . y <= t}, a = |n| componentwise, by inclusion-exclusion over
    // the eight corners: V = sum_v (-1)^{|v|} max(0, t - a.v)^3 / (6 a1 a2 a3). Components are
    // kept >= 1e-3 so the division stays well conditioned (the plane barely moves).
    double a[3];
    for (int k = 0; k < 3; ++k) a[k] = std::max(std::abs(n[k]), 1e-3);
    const double t = 0.5 * (a[0] + a[1] + a[2]) - dc;
    double v = 0.0;
    for (int m = 0; m < 8; ++m) {
        const int b0 = m & 1, b1 = (m >> 1) & 1, b2 = (m >> 2) & 1;
        // without a branch (corners behind the plane add a zero): one that depends on the
        // cell's place is mispredicted often in the table build
        const double s = std::max(0.0, t - (b0 * a[0] + b1 * a[1] + b2 * a[2]));
        v += ((b0 + b1 + b2) & 1 ? -1.0 : 1.0) * s * s * s;
    }
    v /= 6.0 * a[0] * a[1] * a[2];
    return std::min(1.0, std::max(0.0, v));
}

}  // namespace

double cell_solid_fraction(double d, const std::array<double, 3>& n, double r) {
    const double m[3] = {n[0], n[1], n[2]};
    return plane_fraction(d, m, r);
}

namespace {

using Entry = CouplingWorkspace::Entry;

// The largest |coordinate| of a sphere centre on a periodic axis (cells): far beyond any run,
// and small enough that the centre keeps its fraction of a cell in a double.
constexpr double kMaxPeriodicCoordinate = 1e12;

// The one order of a cell's shares, whatever order the threads found them in (it varies from
// run to run): by fraction, largest first, then by sphere index, then by position (a sphere
// that covers the cell through two periodic images). A cell covered by more spheres than
// kMaxShare keeps the first kMaxShare in this order.
inline bool share_before(const Share& a, const Share& b) {
    if (a.eps != b.eps) return a.eps > b.eps;
    if (a.pid != b.pid) return a.pid < b.pid;
    for (int q = 0; q < 3; ++q)
        if (a.r[q] != b.r[q]) return a.r[q] < b.r[q];
    return false;
}

// A coupled cell's total fraction and weight, and its shares' weights and solid velocities
// (its count shares from s, in their final order).
inline void weigh(CoupledCell& c, Share* s, const ParticleSet& particles, Weighting wfun, double tau,
                  double overlap_cap) {
    double sum = 0.0;
    for (int q = 0; q < c.count; ++q) sum += s[q].eps;
    const double eps = std::min(1.0, sum);
    c.eps = float(eps);
    double B = weight_of(wfun, eps, tau);
    if (c.count > 1 && sum > 1.0) B = std::min(B, overlap_cap);  // spheres overlapping in the cell
    c.B = float(B);
    for (int q = 0; q < c.count; ++q) {
        Share& sh = s[q];
        sh.Bs = B * sh.eps / sum;
        const double* v = &particles.vel[3 * sh.pid];
        const double* w = &particles.omega[3 * sh.pid];
        const float* r = sh.r;
        // Eq. 10 at the cell centre: u_s = u_p + omega_p x (x - x_p)
        sh.us[0] = float(v[0] + w[1] * r[2] - w[2] * r[1]);
        sh.us[1] = float(v[1] + w[2] * r[0] - w[0] * r[2]);
        sh.us[2] = float(v[2] + w[0] * r[1] - w[1] * r[0]);
    }
}

}  // namespace

void check_particles(const ParticleSet& p) {
    const long n = p.size();
    auto bad_size = [&](const char* what, size_t got, long want) {
        if (static_cast<long>(got) != want)
            throw ConfigError(std::string("particles: ") + what + " has " + std::to_string(got) +
                              " values; expected " + std::to_string(want) + " for " +
                              std::to_string(n) + " particles");
    };
    bad_size("pos", p.pos.size(), 3 * n);
    bad_size("vel", p.vel.size(), 3 * n);
    bad_size("omega", p.omega.size(), 3 * n);
    for (long i = 0; i < n; ++i) {
        if (!std::isfinite(p.radius[i]) || p.radius[i] <= 0.0)
            throw ConfigError("particle " + std::to_string(i) + ": radius = " + fmt(p.radius[i]) +
                              " cells; must be finite and > 0");
        for (int k = 0; k < 3; ++k) {
            const double vals[3] = {p.pos[3 * i + k], p.vel[3 * i + k], p.omega[3 * i + k]};
            const char* names[3] = {"position", "velocity", "angular velocity"};
            for (int q = 0; q < 3; ++q)
                if (!std::isfinite(vals[q]))
                    throw ConfigError("particle " + std::to_string(i) + ": " + names[q] +
                                      " component " + std::to_string(k) + " is not finite");
        }
        double v2 = 0.0;
        for (int k = 0; k < 3; ++k) v2 += p.vel[3 * i + k] * p.vel[3 * i + k];
        if (v2 >= 1.0)
            throw ConfigError("particle " + std::to_string(i) + ": speed " + fmt(std::sqrt(v2)) +
                              " cells per lattice step; a particle may move less than one cell "
                              "per step (and should stay below 0.1 for low Mach): use a smaller "
                              "lattice time step");
    }
}

void check_particles_fit(const std::array<int, 3>& shape, const std::array<bool, 3>& periodic,
                         const ParticleSet& p) {
    for (long i = 0; i < p.size(); ++i)
        for (int k = 0; k < 3; ++k) {
            if (!periodic[k]) continue;
            const double R = p.radius[i], limit = 0.5 * double(shape[k]);
            if (R > limit)
                throw ConfigError("particle " + std::to_string(i) + ": radius = " + fmt(R) +
                                  " cells is larger than half the lattice along the periodic axis " +
                                  axis_name(k) + " (" + std::to_string(shape[k]) + " cells): the limit is " +
                                  fmt(limit) + " cells, beyond which a sphere overlaps its own "
                                  "periodic image; use a larger lattice or a wall on that axis");
            const double x = p.pos[3 * i + k];
            if (std::abs(x) > kMaxPeriodicCoordinate)
                throw ConfigError("particle " + std::to_string(i) + ": position component " + axis_name(k) +
                                  " = " + fmt(x) + " cells is too far from the lattice on the periodic axis " +
                                  axis_name(k) + ": |" + axis_name(k) + "| must be at most " +
                                  fmt(kMaxPeriodicCoordinate) + " cells");
        }
}

namespace {

// Sphere p's box of cells: [lo[k], hi[k]) per axis (z counted from the lattice's z_origin),
// clipped to the lattice on the axes that do not wrap (the cells outside are left out anyway), so that the work stays within the lattice
// whatever the radius. Spheres under one cell in radius keep a margin of their box's width
// around the lattice: their fractions are scaled by the sum over all the cells they cover,
// inside the lattice or not. Periodic axes need no clipping: a radius there is at most half
// the lattice (check_particles_fit). False for an empty box.
inline bool sphere_box(const double* xp, double R, const std::array<int, 3>& shape,
                       const std::array<bool, 3>& periodic, long z_origin, long (&lo)[3], long (&hi)[3]) {
    bool empty = false;
    for (int k = 0; k < 3; ++k) {
        double l = std::floor(xp[k] - R - 1.0), h = std::ceil(xp[k] + R + 1.0);
        if (!periodic[k]) {
            const double margin = R >= 1.0 ? 0.0 : 4.0, n = double(shape[k]), o = k == 2 ? double(z_origin) : 0.0;
            l = std::max(l, o - margin);
            h = std::min(h, o + n + margin);
            if (!(l < h)) empty = true;
        }
        lo[k] = empty ? 0 : static_cast<long>(l);
        hi[k] = empty ? 0 : static_cast<long>(h);
    }
    return !empty;
}

// The fractions of cells whose farthest corner lies outside a sphere of radius R, the cell
// centre minus the sphere's centre at (x[q], y[q], z[q]): plane_fraction at each centre's
// distance, along its direction (the same operations, without branches, over the batch).
inline void edge_fractions(long n, const double* x, const double* y, const double* z, double R, double* e) {
    constexpr double half_diag = 0.8660254037844386;  // sqrt(3)/2
    const double shift = R >= 1.0 ? 1.0 / (12.0 * R) : 0.0;  // see plane_fraction
#pragma omp simd
    for (long q = 0; q < n; ++q) {
        const double dist = std::sqrt(x[q] * x[q] + y[q] * y[q] + z[q] * z[q]);
        const bool centre = !(dist > 0.0);
        const double a0 = std::max(std::abs(centre ? 0.0 : x[q] / dist), 1e-3);
        const double a1 = std::max(std::abs(centre ? 0.0 : y[q] / dist), 1e-3);
        const double a2 = std::max(std::abs(centre ? 1.0 : z[q] / dist), 1e-3);
        const double d = dist - R, dc = d + shift;
        const double t = 0.5 * (a0 + a1 + a2) - dc;
        // the eight corners in the order of plane_fraction
        const double s0 = std::max(0.0, t), s1 = std::max(0.0, t - a0), s2 = std::max(0.0, t - a1);
        const double s3 = std::max(0.0, t - (a0 + a1)), s4 = std::max(0.0, t - a2);
        const double s5 = std::max(0.0, t - (a0 + a2)), s6 = std::max(0.0, t - (a1 + a2));
        const double s7 = std::max(0.0, t - (a0 + a1 + a2));
        double v = s0 * s0 * s0;
        v -= s1 * s1 * s1;
        v -= s2 * s2 * s2;
        v += s3 * s3 * s3;
        v -= s4 * s4 * s4;
        v += s5 * s5 * s5;
        v += s6 * s6 * s6;
        v -= s7 * s7 * s7;
        v /= 6.0 * a0 * a1 * a2;
        const double f = std::min(1.0, std::max(0.0, v));
        e[q] = d <= -half_diag ? 1.0 : (dc >= half_diag ? 0.0 : f);
    }
}

// The cells of row (j, k) (unwrapped) of a sphere's box [lo0, hi0) in x that the sphere can
// cover, in the order of i, with r = cell centre - centre: full(i, r) for those it covers
// wholly, edge(i, r) for those it covers in part (fraction by edge_fractions, 0 possible).
template <class Full, class Edge>
inline void covered_row(const double* xp, double R, long lo0, long hi0, long j, long k, Full&& full, Edge&& edge) {
    // The row's cells whose nearest point can lie inside the sphere: none where the row's
    // (y, z) distance alone reaches R, else |x - x_p| < 1/2 + the sphere's half chord at that
    // distance (the exact test follows per cell).
    double near_yz = 0.0;
    for (const double d : {std::abs(double(j) + 0.5 - xp[1]), std::abs(double(k) + 0.5 - xp[2])})
        near_yz += d > 0.5 ? (d - 0.5) * (d - 0.5) : 0.0;
    if (near_yz >= R * R) return;
    const double half = 0.5 + std::sqrt(R * R - near_yz);
    // in doubles, then cast: within [lo, hi], whatever the radius
    const long i0 = static_cast<long>(std::max(double(lo0), std::floor(xp[0] - 0.5 - half)));
    const long i1 = static_cast<long>(std::min(double(hi0), std::ceil(xp[0] - 0.5 + half) + 1.0));
    // the row's parts of the tests below (per axis, added in axis order)
    const double ry = double(j) + 0.5 - xp[1], rz = double(k) + 0.5 - xp[2];
    const double ay = std::abs(ry), az = std::abs(rz);
    const double far_y = (ay + 0.5) * (ay + 0.5), far_z = (az + 0.5) * (az + 0.5);
    const double near_y = ay > 0.5 ? (ay - 0.5) * (ay - 0.5) : 0.0;
    const double near_z = az > 0.5 ? (az - 0.5) * (az - 0.5) : 0.0;
    for (long i = i0; i < i1; ++i) {
        const double rx = double(i) + 0.5 - xp[0], ax = std::abs(rx);
        // Exact tests: the cube's nearest point outside the sphere means no cover, its
        // farthest corner inside means full cover.
        const double near2 = (ax > 0.5 ? (ax - 0.5) * (ax - 0.5) : 0.0) + near_y + near_z;
        if (near2 >= R * R) continue;
        const double far2 = (ax + 0.5) * (ax + 0.5) + far_y + far_z;
        if (far2 > R * R)
            edge(i, rx, ry, rz);
        else
            full(i, rx, ry, rz);
    }
}

// p modulo n in [0, n)
inline long wrap_index(long p, long n) { return ((p % n) + n) % n; }

}  // namespace

void build_coupled_cells(const std::array<int, 3>& shape, const std::array<bool, 3>& periodic,
                         const ParticleSet& particles, Weighting wfun, double tau,
                         std::vector<int>& slot, std::vector<CoupledCell>& cells,
                         std::vector<Share>& shares, CouplingWorkspace& work,
                         CouplingStats& stats, double overlap_cap, long z_origin) {
    if (static_cast<long>(slot.size()) != long(shape[0]) * shape[1] * shape[2])
        throw ConfigError("build_coupled_cells: slot map must have one entry per lattice cell");
    const auto t0 = std::chrono::steady_clock::now();
    auto t_lap = t0;
    const auto lap = [&t_lap] {
        const auto t = std::chrono::steady_clock::now();
        const double s = std::chrono::duration<double>(t - t_lap).count();
        t_lap = t;
        return s;
    };
    check_particles(particles);
    check_particles_fit(shape, periodic, particles);
    const long np = particles.size();
    const long nx = shape[0], ny = shape[1], nz = shape[2];
    // The work goes by z plane of cells (plane u: cells [u * plane, (u + 1) * plane)): each
    // plane's entries are listed, counted and made records of by one thread, in an order that
    // does not depend on the threads (by sphere, then by cell), and no two threads touch one
    // cell's records.
    const long plane = nx * ny;
    if (plane > long(INT_MAX))
        throw ConfigError("build_coupled_cells: " + std::to_string(plane) + " cells in a z plane, more than the " +
                          std::to_string(INT_MAX) + " the table build can index");
    // The spheres of each plane, in sphere order, with the plane's z in the sphere's box
    // (unwrapped: a sphere can reach a plane through two periodic images): a counting sort.
    auto& at = work.plane_first;  // plane u's spheres: sphere[at[u] .. at[u + 1])
    auto& sphere = work.plane_spheres;
    at.assign(static_cast<size_t>(nz) + 1, 0);
    if (z_origin != 0 && periodic[2])
        throw ConfigError("build_coupled_cells: z_origin = " + std::to_string(z_origin) +
                          " needs a z axis that does not wrap around");
    const auto each_plane = [&](long p, auto&& f) {
        long lo[3], hi[3];
        if (!sphere_box(&particles.pos[3 * p], particles.radius[p], shape, periodic, z_origin, lo, hi)) return;
        for (long k = lo[2]; k < hi[2]; ++k) {
            const long u = k - z_origin;  // the lattice's plane
            if (!periodic[2] && (u < 0 || u >= nz)) continue;
            f(periodic[2] ? wrap_index(k, nz) : u, k);
        }
    };
    for (long p = 0; p < np; ++p) each_plane(p, [&](long u, long) { ++at[size_t(u) + 1]; });
    for (long u = 0; u < nz; ++u) at[size_t(u) + 1] += at[size_t(u)];
    sphere.resize(static_cast<size_t>(at[size_t(nz)]));
    {
        std::vector<long> next(at.begin(), at.end() - 1);
        for (long p = 0; p < np; ++p)
            each_plane(p, [&](long u, long k) { sphere[size_t(next[size_t(u)]++)] = {k, int(p)}; });
    }
    // Spheres under one cell in radius: the plane formula is not meant for them, so their
    // fractions are scaled to the exact sphere volume by the sum over all the cells they cover.
    auto& scale = work.scale;
    scale.assign(static_cast<size_t>(np), 1.0);
    const bool small = std::any_of(particles.radius.begin(), particles.radius.end(), [](double R) { return R < 1.0; });
#pragma omp parallel for schedule(dynamic, 64) if (small)
    for (long p = 0; p < np; ++p) {
        const double R = particles.radius[p];
        if (!small || R >= 1.0) continue;
        const double* xp = &particles.pos[3 * p];
        long lo[3], hi[3];
        if (!sphere_box(xp, R, shape, periodic, z_origin, lo, hi)) continue;
        double sum = 0.0;
        for (long k = lo[2]; k < hi[2]; ++k)
            for (long j = lo[1]; j < hi[1]; ++j)
                covered_row(
                    xp, R, lo[0], hi[0], j, k, [&](long, double, double, double) { sum += 1.0; },
                    [&](long, double rx, double ry, double rz) {
                        double e;
                        edge_fractions(1, &rx, &ry, &rz, R, &e);
                        if (e > 0.0) sum += e;
                    });
        if (sum > 0.0) scale[size_t(p)] = (4.0 / 3.0) * M_PI * R * R * R / sum;
    }
    auto& local = work.local;  // local[u]: the entries of plane u
    local.resize(static_cast<size_t>(nz));

    constexpr int K = CoupledCell::kMaxShare;
    // Per plane: its entries (one per sphere and cell it covers); then the spheres that cover
    // each cell are counted in the lattice-sized slot map itself (-1 = none, -1 - m = m
    // spheres so far), and the plane's covered cells and shares.
    std::vector<long> n_cells(static_cast<size_t>(nz) + 1, 0), n_shares(n_cells.size(), 0);
    int max_share = 0;
    long overflow = 0;
#pragma omp parallel reduction(max : max_share) reduction(+ : overflow)
    {
    // a sphere's cells of one plane covered in part: their r and place, then fractions
    std::vector<double> ex, ey, ez, ee;
    std::vector<int> ecell;
#pragma omp for schedule(dynamic, 1)
    for (long u = 0; u < nz; ++u) {
        std::vector<Entry>& out = local[size_t(u)];
        out.clear();
        for (long q = at[size_t(u)]; q < at[size_t(u) + 1]; ++q) {
            const long p = sphere[size_t(q)].pid, k = sphere[size_t(q)].z;
            const double R = particles.radius[p];
            const double* xp = &particles.pos[3 * p];
            long lo[3], hi[3];
            sphere_box(xp, R, shape, periodic, z_origin, lo, hi);
            const double s = scale[size_t(p)];
            const auto add = [&](long c, double e, double rx, double ry, double rz) {
                const float eps = R < 1.0 ? float(double(float(e)) * s) : float(e);
                out.push_back({int(c), int(p), eps, {float(rx), float(ry), float(rz)}});
            };
            ex.clear();
            ey.clear();
            ez.clear();
            ecell.clear();
            for (long j = lo[1]; j < hi[1]; ++j) {
                long jw = j;
                if (jw < 0 || jw >= ny) {
                    if (!periodic[1]) continue;
                    jw = wrap_index(jw, ny);
                }
                const long row = nx * jw;
                const auto place = [&](long i) {  // the cell's place in the plane, -1 outside
                    if (i >= 0 && i < nx) return row + i;
                    return periodic[0] ? row + wrap_index(i, nx) : -1L;
                };
                covered_row(
                    xp, R, lo[0], hi[0], j, k,
                    [&](long i, double rx, double ry, double rz) {
                        const long c = place(i);
                        if (c >= 0) add(c, 1.0, rx, ry, rz);
                    },
                    [&](long i, double rx, double ry, double rz) {
                        const long c = place(i);
                        if (c < 0) return;
                        ex.push_back(rx);
                        ey.push_back(ry);
                        ez.push_back(rz);
                        ecell.push_back(int(c));
                    });
            }
            ee.resize(ex.size());
            edge_fractions(long(ex.size()), ex.data(), ey.data(), ez.data(), R, ee.data());
            for (size_t w = 0; w < ee.size(); ++w)
                if (ee[w] > 0.0) add(ecell[w], ee[w], ex[w], ey[w], ez[w]);
        }
        const long base = u * plane;
        std::fill(slot.begin() + base, slot.begin() + base + plane, -1);
        for (const Entry& en : out) --slot[size_t(base + en.cell)];
        for (long c = base; c < base + plane; ++c) {
            if (slot[c] >= -1) continue;
            const int m = -1 - slot[c];
            ++n_cells[size_t(u) + 1];
            n_shares[size_t(u) + 1] += std::min(m, K);
            max_share = std::max(max_share, m);
            if (m > K) ++overflow;
        }
    }
    }
    stats = CouplingStats{};
    stats.times.spheres = lap();
    stats.particles = np;
    stats.max_share = max_share;
    stats.overflow_cells = overflow;
    for (long u = 0; u < nz; ++u) {
        n_cells[size_t(u) + 1] += n_cells[size_t(u)];
        n_shares[size_t(u) + 1] += n_shares[size_t(u)];
    }
    if (n_shares[size_t(nz)] > long(INT_MAX)) {
        for (long u = 0; u < nz; ++u)
            for (const Entry& en : local[size_t(u)]) slot[size_t(u * plane + en.cell)] = -1;
        throw ConfigError("particles: " + std::to_string(n_shares[size_t(nz)]) + " sphere shares of cells, more than the " +
                          std::to_string(INT_MAX) + " the coupling can index");
    }
    // Per plane: one record per covered cell, in cell order (the collision sweep visits the
    // cells in that order, so its reads of the table are sequential), with room for at most K
    // shares; then the shares, a cell with more than K spheres keeping the K first in the
    // order of share_before; then the shares put in that order and the weights and solid
    // velocities, while the plane's records are in the caches. Every field is set here: no
    // serial fill of the new sizes.
    detail::resize_with_headroom(cells, static_cast<size_t>(n_cells[size_t(nz)]));
    detail::resize_with_headroom(shares, static_cast<size_t>(n_shares[size_t(nz)]));
    // per plane: fully covered cells and the sum of eps, added in plane order below
    std::vector<long> n_covered(static_cast<size_t>(nz), 0);
    std::vector<double> plane_volume(static_cast<size_t>(nz), 0.0);
#pragma omp parallel for schedule(dynamic, 1)
    for (long u = 0; u < nz; ++u) {
        const long base = u * plane;
        long k = n_cells[size_t(u)], total = n_shares[size_t(u)];
        for (long c = base; c < base + plane; ++c) {
            if (slot[c] >= -1) continue;
            const int m = -1 - slot[c];
            slot[c] = int(k);
            cells[k].cell = c;
            cells[k].first = int(total);
            cells[k].count = 0;
            ++k;
            total += std::min(m, K);
        }
        for (const Entry& en : local[size_t(u)]) {
            CoupledCell& c = cells[slot[size_t(base + en.cell)]];
            int at_q = c.count;
            if (c.count == K) {
                at_q = 0;
                for (int q = 1; q < K; ++q)
                    if (share_before(shares[c.first + at_q], shares[c.first + q])) at_q = q;
                Share cand;
                cand.pid = en.pid;
                cand.eps = en.eps;
                for (int q = 0; q < 3; ++q) cand.r[q] = en.r[q];
                if (!share_before(cand, shares[c.first + at_q])) continue;
            } else {
                ++c.count;
            }
            Share& sh = shares[c.first + at_q];
            sh.pid = en.pid;
            sh.eps = en.eps;
            for (int q = 0; q < 3; ++q) sh.r[q] = en.r[q];
        }
        long covered = 0;
        double volume = 0.0;
        for (long cc = n_cells[size_t(u)]; cc < n_cells[size_t(u) + 1]; ++cc) {
            Share* const s = shares.data() + cells[cc].first;
            for (int q = 1; q < cells[cc].count; ++q)
                for (int a = q; a > 0 && share_before(s[a], s[a - 1]); --a) std::swap(s[a], s[a - 1]);
            weigh(cells[cc], s, particles, wfun, tau, overlap_cap);
            if (cells[cc].eps >= 1.0f) ++covered;
            volume += double(cells[cc].eps);
        }
        n_covered[size_t(u)] = covered;
        plane_volume[size_t(u)] = volume;
    }
    stats.times.fill = lap();
    long covered = 0;
    double volume = 0.0;
    for (long u = 0; u < nz; ++u) {
        covered += n_covered[size_t(u)];
        volume += plane_volume[size_t(u)];
    }
    stats.covered_cells = covered;
    stats.solid_volume = volume;
    stats.coupled_cells = static_cast<long>(cells.size());
    stats.update_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace lbm

#include "psc/radius_table.hpp"

namespace lbm {

double hydrodynamic_radius_offset(double R, double tau, Collision collision, Weighting weighting,
                                  bool relax_covered) {
    namespace rt = radius_table;
    if (weighting != Weighting::NobleTorczynski) return 0.0;
    const auto& table = collision == Collision::TRT ? (relax_covered ? rt::trt_relax : rt::trt)
                                                    : (relax_covered ? rt::bgk_relax : rt::bgk);
    // trt_relax has radii of its own (the dense arrays' whole periods, scripts/calibrate_radius.py --dense)
    const double* const radii = collision == Collision::TRT && relax_covered ? rt::radius_trt_relax : rt::radius;
    // the bracketing nodes and the weight of the upper one along a strictly increasing axis,
    // in the coordinate u (clamped to the nodes' range)
    const auto bracket = [](const double* nodes, int n, double x, auto&& u, int& k, double& w) {
        k = 0;
        w = 0.0;
        if (n == 1 || x <= nodes[0]) return;
        if (x >= nodes[n - 1]) {
            k = n - 2;
            w = 1.0;
            return;
        }
        while (k < n - 2 && x > nodes[k + 1]) ++k;
        w = (u(x) - u(nodes[k])) / (u(nodes[k + 1]) - u(nodes[k]));
    };
    int i, j;
    double wi, wj;
    bracket(radii, rt::kRadii, R, [](double r) { return 1.0 / r; }, i, wi);
    // beyond the largest radius: on along the last segment's line in 1/R, to 1/R = 0
    if (rt::kRadii > 1 && R > radii[rt::kRadii - 1])
        wi = (1.0 / R - 1.0 / radii[i]) / (1.0 / radii[i + 1] - 1.0 / radii[i]);
    bracket(rt::tau, rt::kTaus, tau, [](double t) { return std::log(t - 0.5); }, j, wj);
    const int i1 = rt::kRadii > 1 ? i + 1 : i, j1 = rt::kTaus > 1 ? j + 1 : j;
    return (1 - wi) * ((1 - wj) * table[i][j] + wj * table[i][j1]) + wi * ((1 - wj) * table[i1][j] + wj * table[i1][j1]);
}

}  // namespace lbm
