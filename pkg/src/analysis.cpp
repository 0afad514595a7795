// Detachment indicators (Eqs. 13-16): see analysis.hpp for the API and doc/detachment.md for the
// derivation of the sliding index and the rules for degenerate contacts.
#include "analysis.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "lbm/format.hpp"

// OpenMP pragmas that vanish (without an unknown-pragma warning) in a build without OpenMP.
#ifdef _OPENMP
#define YADELBM_OMP(directive) _Pragma(#directive)
#else
#define YADELBM_OMP(directive)
#endif

namespace yadelbm::analysis {

namespace {

// Below this many contacts (or position entries) the OpenMP team is not started.
constexpr std::size_t kParallelThreshold = 4096;

// ---- small vector helpers ----------------------------------------------------------------------

inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

inline Vec3 axpy(const Vec3& x, double a, const Vec3& y) {  // x + a y
    return {x[0] + a * y[0], x[1] + a * y[1], x[2] + a * y[2]};
}

// Euclidean norm without spurious overflow or underflow of the squares.
inline double norm(const Vec3& v) {
    const double big = std::max({std::abs(v[0]), std::abs(v[1]), std::abs(v[2])});
    if (big == 0.0) return 0.0;
    if (big > 1e-150 && big < 1e150) return std::sqrt(dot(v, v));
    const Vec3 s{v[0] / big, v[1] / big, v[2] / big};
    return big * std::sqrt(dot(s, s));
}

inline Vec3 scaled(const Vec3& v, double a) { return {a * v[0], a * v[1], a * v[2]}; }

inline bool finite(const Vec3& v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// ---- messages ----------------------------------------------------------------------------------

using lbm::fmt;

std::string fmt(const Vec3& v) { return "(" + fmt(v[0]) + ", " + fmt(v[1]) + ", " + fmt(v[2]) + ")"; }

std::string at(std::size_t i) { return "[" + std::to_string(i) + "]"; }

[[noreturn]] void bad(const std::string& name, const std::string& value, const std::string& allowed) {
    throw InputError(name + " = " + value + " is not allowed: expected " + allowed);
}

// ---- validation --------------------------------------------------------------------------------

inline bool contact_ok(const Contact& c) {
    return finite(c.fn_on_p) && finite(c.ft_on_p) && finite(c.normal_p_to_q) &&
           norm(c.normal_p_to_q) > 0.0 && std::isfinite(c.kn) && c.kn >= 0.0 &&
           std::isfinite(c.kt) && c.kt >= 0.0 && std::isfinite(c.tanphi) && c.tanphi > 0.0;
}

// Throws for the first bad field of c; suffix is "" or "[i]" (the contact's index).
void check_contact(const Contact& c, const std::string& suffix) {
    const std::string vec = "three finite numbers";
    if (!finite(c.fn_on_p)) bad("fn_on_p" + suffix, fmt(c.fn_on_p), vec);
    if (!finite(c.ft_on_p)) bad("ft_on_p" + suffix, fmt(c.ft_on_p), vec);
    if (!finite(c.normal_p_to_q) || !(norm(c.normal_p_to_q) > 0.0))
        bad("normal_p_to_q" + suffix, fmt(c.normal_p_to_q),
            "a finite, nonzero vector (the contact normal from p towards its neighbour)");
    if (!std::isfinite(c.kn) || c.kn < 0.0)
        bad("kn" + suffix, fmt(c.kn), "a finite number >= 0 (the normal stiffness)");
    if (!std::isfinite(c.kt) || c.kt < 0.0)
        bad("kt" + suffix, fmt(c.kt), "a finite number >= 0 (the tangential stiffness)");
    if (!std::isfinite(c.tanphi) || !(c.tanphi > 0.0))
        bad("tanphi" + suffix, fmt(c.tanphi), "a finite number > 0 (the friction coefficient)");
}

void check_options(const IndexOptions& opt) {
    if (!std::isfinite(opt.fn_min) || opt.fn_min < 0.0)
        bad("fn_min", fmt(opt.fn_min), "a finite number >= 0 (force units)");
    if (!std::isfinite(opt.sliding_tol) || opt.sliding_tol < 0.0 || opt.sliding_tol >= 1.0)
        bad("sliding_tol", fmt(opt.sliding_tol), "a number in [0, 1)");
}

// ---- the kernels (inputs already validated) ----------------------------------------------------

struct Evaluation {
    double p;
    ContactState state;
};

// P of contact c for the unit direction m (has_direction = false: no direction, P = 0).
inline Evaluation evaluate(const Contact& c, const Vec3& m, bool has_direction,
                           const IndexOptions& opt) {
    const Vec3 n = scaled(c.normal_p_to_q, 1.0 / norm(c.normal_p_to_q));
    const double fn = -dot(c.fn_on_p, n);  // compressive normal force, > 0 when loaded
    if (!(fn > opt.fn_min)) return {0.0, kUnloaded};

    const Vec3 ft = axpy(c.ft_on_p, -dot(c.ft_on_p, n), n);  // tangential part of the force on p
    const double ft_mag = norm(ft);
    ContactState state = kLoaded;
    if (ft_mag >= c.tanphi * fn * (1.0 - opt.sliding_tol)) state |= kSliding;
    if (!has_direction) return {0.0, static_cast<ContactState>(state | kNoDirection)};

    const double mn = dot(m, n);  // m . m_i
    if (ft_mag == 0.0) {
        // One-sided limit: any displacement loads the spring, d|Ft| = kt |m_t| delta.
        const double mt = norm(axpy(m, -mn, n));
        const double p = -(c.kt * mt / fn) / c.tanphi;
        return {p + 0.0, static_cast<ContactState>(state | kUnsheared)};  // + 0.0: no -0
    }
    // t_i = -ft / |Ft|, so t_i . m = -(ft . m) / |Ft| (ft is tangential: t_i . m = t_i . m_t).
    const double tm = -dot(ft, m) / ft_mag;
    // P = (1/tanphi)(|Ft|/N)[kn (m.m_i)/N - kt (t_i.m)/|Ft|], written without dividing by |Ft|.
    const double normal_term = c.kn * mn * ft_mag / fn / fn;
    const double tangential_term = c.kt * tm / fn;
    return {(normal_term - tangential_term) / c.tanphi + 0.0, state};
}

ParticleIndex particle_kernel(const Contact* contacts, std::size_t n, const Vec3& fluid_force,
                              const IndexOptions& opt, double* p_out, ContactState* state_out) {
    const double f_mag = norm(fluid_force);
    const bool has_direction = f_mag > 0.0;
    const Vec3 m = has_direction ? scaled(fluid_force, 1.0 / f_mag) : Vec3{0.0, 0.0, 0.0};
    ParticleIndex r;
    double contact_force_sum = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
        const Contact& c = contacts[k];
        const Evaluation e = evaluate(c, m, has_direction, opt);
        if (p_out) p_out[k] = e.p;
        if (state_out) state_out[k] = e.state;
        if (e.state & kUnloaded) {
            ++r.unloaded;
            continue;
        }
        ++r.cn;
        if (e.state & kSliding) ++r.sliding;
        if (e.p > 0.0)
            ++r.delta;
        else if (e.p < 0.0)
            --r.delta;
        const Vec3 total{c.fn_on_p[0] + c.ft_on_p[0], c.fn_on_p[1] + c.ft_on_p[1],
                         c.fn_on_p[2] + c.ft_on_p[2]};
        contact_force_sum += norm(total);
    }
    if (r.cn == 0)
        r.cr = 0.0;
    else if (!has_direction)
        r.cr = std::numeric_limits<double>::infinity();
    else
        r.cr = contact_force_sum / static_cast<double>(r.cn) / f_mag;
    return r;
}

}  // namespace

// ---- sliding index and particle indices ----------------------------------------------------------

double sliding_index(const Contact& c, const Vec3& m, ContactState* state,
                     const IndexOptions& opt) {
    check_options(opt);
    check_contact(c, "");
    const double m_mag = finite(m) ? norm(m) : 0.0;
    if (!finite(m) || !(m_mag > 0.0))
        bad("m", fmt(m), "a finite, nonzero vector (the direction of the fluid force on p)");
    const Evaluation e = evaluate(c, scaled(m, 1.0 / m_mag), true, opt);
    if (state) *state = e.state;
    return e.p;
}

double mobilisation(const Contact& c, const IndexOptions& opt) {
    check_options(opt);
    check_contact(c, "");
    const Vec3 n = scaled(c.normal_p_to_q, 1.0 / norm(c.normal_p_to_q));
    const double fn = -dot(c.fn_on_p, n);
    if (!(fn > opt.fn_min)) return 0.0;
    const Vec3 ft = axpy(c.ft_on_p, -dot(c.ft_on_p, n), n);
    return norm(ft) / fn / c.tanphi;
}

ParticleIndex particle_index(const std::vector<Contact>& contacts, const Vec3& fluid_force,
                             const IndexOptions& opt, double* p_out, ContactState* state_out) {
    check_options(opt);
    for (std::size_t k = 0; k < contacts.size(); ++k) check_contact(contacts[k], at(k));
    if (!finite(fluid_force)) bad("fluid_force", fmt(fluid_force), "three finite numbers");
    return particle_kernel(contacts.data(), contacts.size(), fluid_force, opt, p_out, state_out);
}

void particle_indices(const std::int64_t* offsets, std::size_t n_particles,
                      const Contact* contacts, std::size_t n_contacts, const Vec3* fluid_force,
                      const BatchOutput& out, const IndexOptions& opt) {
    check_options(opt);
    if (!offsets) throw InputError("offsets is missing: expected n_particles + 1 = " +
                                   std::to_string(n_particles + 1) + " entries");
    if (n_contacts > 0 && !contacts)
        throw InputError("contacts is missing: expected " + std::to_string(n_contacts) +
                         " contacts");
    if (n_particles > 0 && !fluid_force)
        throw InputError("fluid_force is missing: expected " + std::to_string(n_particles) +
                         " vectors");

    // CSR offsets: 0 = offsets[0] <= offsets[1] <= ... <= offsets[n] = n_contacts.
    if (offsets[0] != 0) bad("offsets[0]", std::to_string(offsets[0]), "0");
    for (std::size_t i = 0; i < n_particles; ++i)
        if (offsets[i + 1] < offsets[i])
            bad("offsets" + at(i + 1), std::to_string(offsets[i + 1]),
                "a non-decreasing sequence (offsets" + at(i) + " = " +
                    std::to_string(offsets[i]) + ")");
    if (offsets[n_particles] != static_cast<std::int64_t>(n_contacts))
        bad("offsets" + at(n_particles), std::to_string(offsets[n_particles]),
            "the number of contacts, " + std::to_string(n_contacts) +
                " (offsets has n_particles + 1 entries)");

    // Contacts and fluid forces: find the first bad entry in parallel, then name it.
    const auto nc = static_cast<std::int64_t>(n_contacts);
    const auto np = static_cast<std::int64_t>(n_particles);
    std::int64_t first_bad_contact = nc;
    YADELBM_OMP(omp parallel for schedule(static) reduction(min : first_bad_contact)
                    if (n_contacts > kParallelThreshold))
    for (std::int64_t k = 0; k < nc; ++k)
        if (!contact_ok(contacts[k])) first_bad_contact = std::min(first_bad_contact, k);
    if (first_bad_contact < nc) {
        const auto k = static_cast<std::size_t>(first_bad_contact);
        check_contact(contacts[k], at(k));
    }
    for (std::size_t i = 0; i < n_particles; ++i)
        if (!finite(fluid_force[i]))
            bad("fluid_force" + at(i), fmt(fluid_force[i]), "three finite numbers");

    YADELBM_OMP(omp parallel for schedule(dynamic, 64) if (n_contacts > kParallelThreshold))
    for (std::int64_t i = 0; i < np; ++i) {
        const auto begin = static_cast<std::size_t>(offsets[i]);
        const auto count = static_cast<std::size_t>(offsets[i + 1] - offsets[i]);
        const ParticleIndex r =
            particle_kernel(contacts + begin, count, fluid_force[i], opt,
                            out.p ? out.p + begin : nullptr, out.state ? out.state + begin : nullptr);
        if (out.delta) out.delta[i] = r.delta;
        if (out.cn) out.cn[i] = r.cn;
        if (out.unloaded) out.unloaded[i] = r.unloaded;
        if (out.sliding) out.sliding[i] = r.sliding;
        if (out.cr) out.cr[i] = r.cr;
    }
}

void particle_indices(const std::vector<std::int64_t>& offsets,
                      const std::vector<Contact>& contacts, const std::vector<Vec3>& fluid_force,
                      BatchResult& result, const IndexOptions& opt) {
    if (offsets.empty())
        throw InputError("offsets is empty: expected n_particles + 1 entries (at least [0])");
    const std::size_t n = offsets.size() - 1;
    if (fluid_force.size() != n)
        throw InputError("fluid_force has " + std::to_string(fluid_force.size()) +
                         " entries and is not allowed: expected one per particle, " +
                         std::to_string(n) + " (offsets has n_particles + 1 entries)");
    result.delta.resize(n);
    result.cn.resize(n);
    result.unloaded.resize(n);
    result.sliding.resize(n);
    result.cr.resize(n);
    result.p.resize(contacts.size());
    result.state.resize(contacts.size());
    BatchOutput out;
    out.delta = result.delta.data();
    out.cn = result.cn.data();
    out.unloaded = result.unloaded.data();
    out.sliding = result.sliding.data();
    out.cr = result.cr.data();
    out.p = result.p.data();
    out.state = result.state.data();
    particle_indices(offsets.data(), n, contacts.data(), contacts.size(), fluid_force.data(), out,
                     opt);
}

// ---- TMSD and its log-log slope ------------------------------------------------------------------

void tmsd(const double* positions, std::size_t n_times, std::size_t n_particles, double* out) {
    if (n_times < 1)
        bad("positions: number of record times", std::to_string(n_times), "at least 1");
    if (n_particles < 1)
        bad("positions: number of particles", std::to_string(n_particles),
            "at least 1 (the mean over no particle is undefined)");
    if (!positions || !out) throw InputError("tmsd: positions and out must not be null");
    const std::size_t stride = 3 * n_particles;
    const std::size_t total = n_times * stride;
    const auto total_i = static_cast<std::int64_t>(total);
    std::int64_t first_bad = total_i;
    YADELBM_OMP(omp parallel for schedule(static) reduction(min : first_bad)
                    if (total > kParallelThreshold))
    for (std::int64_t k = 0; k < total_i; ++k)
        if (!std::isfinite(positions[k])) first_bad = std::min(first_bad, k);
    if (first_bad < total_i) {
        const auto k = static_cast<std::size_t>(first_bad);
        bad("positions[" + std::to_string(k / stride) + ", " + std::to_string((k % stride) / 3) +
                ", " + std::to_string(k % 3) + "]",
            fmt(positions[k]), "a finite number");
    }

    const auto nt = static_cast<std::int64_t>(n_times);
    const double inv_n = 1.0 / static_cast<double>(n_particles);
    YADELBM_OMP(omp parallel for schedule(static) if (total > kParallelThreshold))
    for (std::int64_t t = 0; t < nt; ++t) {
        const double* r = positions + static_cast<std::size_t>(t) * stride;
        double sum = 0.0;
        for (std::size_t k = 0; k < stride; ++k) {
            const double d = r[k] - positions[k];
            sum += d * d;
        }
        out[t] = sum * inv_n;
    }
}

std::vector<double> tmsd(const std::vector<double>& positions, std::size_t n_times,
                         std::size_t n_particles) {
    if (positions.size() != n_times * n_particles * 3)
        throw InputError("positions has " + std::to_string(positions.size()) +
                         " numbers and is not allowed: expected n_times x n_particles x 3 = " +
                         std::to_string(n_times * n_particles * 3));
    std::vector<double> out(n_times);
    tmsd(positions.data(), n_times, n_particles, out.data());
    return out;
}

LogLogFit loglog_fit(const double* t, const double* y, std::size_t n, double t_min, double t_max) {
    if (std::isnan(t_min)) bad("t_min", fmt(t_min), "a number (or -inf)");
    if (std::isnan(t_max)) bad("t_max", fmt(t_max), "a number (or +inf)");
    if (t_min > t_max) bad("t_min", fmt(t_min), "t_min <= t_max = " + fmt(t_max));
    if (n > 0 && (!t || !y)) throw InputError("loglog_fit: t and y must not be null");
    auto in_window = [&](std::size_t i) { return t[i] > 0.0 && t[i] >= t_min && t[i] <= t_max; };
    for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(t[i])) bad("t" + at(i), fmt(t[i]), "a finite number");
        if (!std::isfinite(y[i])) bad("y" + at(i), fmt(y[i]), "a finite number");
        if (in_window(i) && !(y[i] > 0.0))
            bad("y" + at(i), fmt(y[i]),
                "a number > 0 at every time of the window (log y), here t" + at(i) + " = " +
                    fmt(t[i]));
    }
    // Two passes: means first, then centred sums (accurate for clustered log t).
    LogLogFit fit;
    double sx = 0.0, sy = 0.0;
    for (std::size_t i = 0; i < n; ++i)
        if (in_window(i)) {
            sx += std::log(t[i]);
            sy += std::log(y[i]);
            ++fit.points;
        }
    if (fit.points < 2)
        throw InputError("the window t_min = " + fmt(t_min) + ", t_max = " + fmt(t_max) +
                         " holds " + std::to_string(fit.points) +
                         " time(s) t > 0 and is not allowed: expected at least two distinct times");
    const double mx = sx / static_cast<double>(fit.points);
    const double my = sy / static_cast<double>(fit.points);
    double sxx = 0.0, sxy = 0.0;
    for (std::size_t i = 0; i < n; ++i)
        if (in_window(i)) {
            const double dx = std::log(t[i]) - mx;
            sxx += dx * dx;
            sxy += dx * (std::log(y[i]) - my);
        }
    if (!(sxx > 0.0))
        throw InputError("the window t_min = " + fmt(t_min) + ", t_max = " + fmt(t_max) +
                         " holds " + std::to_string(fit.points) +
                         " points at a single time and is not allowed: expected at least two "
                         "distinct times");
    fit.slope = sxy / sxx;
    fit.intercept = my - fit.slope * mx;
    return fit;
}

double loglog_slope(const std::vector<double>& t, const std::vector<double>& y, double t_min,
                    double t_max) {
    if (t.size() != y.size())
        throw InputError("y has " + std::to_string(y.size()) +
                         " entries and is not allowed: expected as many as t, " +
                         std::to_string(t.size()));
    return loglog_fit(t.data(), y.data(), t.size(), t_min, t_max).slope;
}

}  // namespace yadelbm::analysis
