#include "cases.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <sstream>

namespace lbm::validation {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string num(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.10g", v);
    return b;
}

// Steps until the velocity field changes by less than tol * max|u| over `chunk` steps.
void run_to_steady(LatticeBase& lat, double tol, int chunk, long max_steps) {
    std::vector<double> rho, u, u_old;
    lat.macroscopic(rho, u_old);
    while (lat.steps_done() < max_steps) {
        // a float lattice cannot resolve changes below its round-off
        if (lat.precision() == Precision::Float) tol = std::max(tol, 1e-7);
        lat.step(chunk);
        lat.macroscopic(rho, u);
        double du = 0, umax = 0;
        for (size_t k = 0; k < u.size(); ++k) {
            du = std::max(du, std::abs(u[k] - u_old[k]));
            umax = std::max(umax, std::abs(u[k]));
        }
        if (du <= tol * umax) return;
        u_old.swap(u);
    }
}

struct PoiseuilleError {
    double l2 = 0, linf = 0;
};

// Force-driven channel between walls at y = -1/2 and y = H - 1/2; periodic in x and z.
PoiseuilleError poiseuille(int H, double tau, Collision col, Precision prec, double tol) {
    LatticeConfig cfg;
    cfg.shape = {1, H, 1};
    cfg.tau = tau;
    cfg.collision = col;
    cfg.boundary = {Boundary::Periodic, Boundary::Wall, Boundary::Periodic};
    const double nu = (tau - 0.5) / 3.0;
    const double umax_target = 0.01;
    const double g = 8.0 * nu * umax_target / (double(H) * H);
    cfg.body_force = {g, 0.0, 0.0};
    auto lat = make_lattice(cfg, prec);
    auto exact = [&](int j) {
        const double y = j + 0.5;
        return g / (2.0 * nu) * y * (H - y);
    };
    // Start from a profile 10% off the exact one, so the run must relax to its own steady state.
    std::vector<double> u0(3 * static_cast<size_t>(H), 0.0);
    for (int j = 0; j < H; ++j) u0[3 * j] = 0.9 * exact(j);
    lat->initialize({}, u0);
    const int chunk = 200;
    run_to_steady(*lat, tol, chunk, 2000000);
    std::vector<double> rho, u;
    lat->macroscopic(rho, u);
    PoiseuilleError e;
    double s_err = 0, s_ref = 0, umax = 0;
    for (int j = 0; j < H; ++j) umax = std::max(umax, exact(j));
    for (int j = 0; j < H; ++j) {
        const double d = u[3 * j] - exact(j);
        s_err += d * d;
        s_ref += exact(j) * exact(j);
        e.linf = std::max(e.linf, std::abs(d) / umax);
    }
    e.l2 = std::sqrt(s_err / s_ref);
    return e;
}

}  // namespace

std::string CaseResult::json() const {
    std::ostringstream s;
    s << "{\n  \"case\": \"" << name << "\",\n  \"quantity\": \"" << quantity
      << "\",\n  \"measured\": " << num(measured) << ",\n  \"reference\": " << num(reference)
      << ",\n  \"rel_error\": " << num(rel_error) << ",\n  \"tolerance\": " << num(tolerance)
      << ",\n  \"passed\": " << (passed() ? "true" : "false") << ",\n  \"resolution\": \""
      << resolution << "\",\n  \"wall_s\": " << num(wall_s) << ",\n  \"details\": {";
    for (size_t k = 0; k < details.size(); ++k)
        s << (k ? ", " : "") << "\"" << details[k].first << "\": " << num(details[k].second);
    s << "}\n}\n";
    return s.str();
}

std::string CaseResult::line() const {
    char b[512];
    std::snprintf(b, sizeof b, "%-34s %-40s measured %.6e  reference %.6e  error %.3e  tolerance %.1e  %s",
                  name.c_str(), quantity.c_str(), measured, reference, rel_error, tolerance,
                  passed() ? "PASS" : "FAIL");
    return b;
}

CaseResult poiseuille_bgk_convergence(bool full, Precision p) {
    const auto t0 = Clock::now();
    // Float storage resolves the steady state to about 1e-7 of the velocity, which is below the
    // discretisation error up to H = 32; double goes on to H = 64 in the full mode.
    const bool dbl = p == Precision::Double;
    std::vector<int> Hs = {8, 16, 32};
    if (full && dbl) Hs.push_back(64);
    const double tau = 0.8;
    CaseResult r;
    r.name = std::string("poiseuille_bgk_order") + (p == Precision::Float ? "_float" : "");
    r.quantity = "observed order of L2 error (BGK, tau=0.8)";
    // Least-squares slope of log(error) against log(H).
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int H : Hs) {
        const auto e = poiseuille(H, tau, Collision::BGK, p, dbl ? 1e-11 : 1e-7);
        r.details.push_back({"l2_error_H" + std::to_string(H), e.l2});
        const double lx = std::log(double(H)), ly = std::log(e.l2);
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
    }
    const double n = double(Hs.size());
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    r.measured = -slope;
    r.reference = 2.0;
    r.rel_error = std::abs(r.measured - 2.0) / 2.0;
    r.tolerance = 0.05;
    r.resolution = "H = 8..";
    r.resolution += std::to_string(Hs.back());
    r.wall_s = seconds_since(t0);
    return r;
}

std::vector<CaseResult> poiseuille_trt_exact(bool full) {
    std::vector<CaseResult> out;
    std::vector<double> taus = {0.6, 1.5};
    if (full) taus.push_back(3.0);
    const int H = full ? 32 : 16;
    for (double tau : taus) {
        const auto t0 = Clock::now();
        const auto e = poiseuille(H, tau, Collision::TRT, Precision::Double, 1e-15);
        CaseResult r;
        char nm[64];
        std::snprintf(nm, sizeof nm, "poiseuille_trt_exact_tau%.2f", tau);
        r.name = nm;
        r.quantity = "max |u - u_exact| / u_max (TRT, magic 3/16)";
        r.measured = e.linf;
        r.reference = 0.0;
        r.rel_error = e.linf;
        r.tolerance = 1e-10;
        r.resolution = "H = " + std::to_string(H);
        r.details.push_back({"tau", tau});
        r.details.push_back({"l2_error", e.l2});
        r.wall_s = seconds_since(t0);
        out.push_back(r);
    }
    return out;
}

CaseResult pressure_channel(bool full, Collision collision) {
    const auto t0 = Clock::now();
    const int H = 32;
    const int L = full ? 128 : 64;
    LatticeConfig cfg;
    cfg.shape = {L, H, 1};
    cfg.tau = 0.8;
    cfg.collision = collision;
    cfg.boundary = {Boundary::Pressure, Boundary::Wall, Boundary::Periodic};
    const double drho = 2e-3;
    cfg.rho_low = 1.0 + 0.5 * drho;
    cfg.rho_high = 1.0 - 0.5 * drho;
    auto lat = make_lattice(cfg);
    run_to_steady(*lat, 1e-9, 500, 400000);
    std::vector<double> rho, u;
    lat->macroscopic(rho, u);
    auto mass_flow = [&](int x) {
        double q = 0;
        for (int y = 0; y < H; ++y) {
            const long c = lat->index(x, y, 0);
            q += rho[c] * u[3 * c];
        }
        return q;
    };
    const double nu = (cfg.tau - 0.5) / 3.0;
    const double dp = D3Q19::cs2 * drho;
    // Pressure imposed at the half-way faces x = -1/2 and x = L - 1/2: length L.
    const double q_ref = double(H) * H * H * dp / (12.0 * nu * L);
    CaseResult r;
    r.name = std::string("pressure_channel_") + (collision == Collision::TRT ? "trt" : "bgk");
    r.quantity = "mass flow rate per unit depth";
    r.measured = mass_flow(L / 2);
    r.reference = q_ref;
    r.rel_error = std::abs(r.measured - q_ref) / q_ref;
    r.tolerance = 0.01;
    r.resolution = std::to_string(L) + " x " + std::to_string(H) + " (H = 32 across)";
    const double qin = mass_flow(0), qout = mass_flow(L - 1);
    r.details.push_back({"inflow", qin});
    r.details.push_back({"outflow", qout});
    r.details.push_back({"inflow_outflow_rel_diff", std::abs(qin - qout) / q_ref});
    r.details.push_back({"steps", double(lat->steps_done())});
    r.wall_s = seconds_since(t0);
    return r;
}

CaseResult taylor_green(bool full, Collision collision, Precision p) {
    const auto t0 = Clock::now();
    const int N = full ? 128 : 64;
    const double tau = 0.8, U = 0.01;
    LatticeConfig cfg;
    cfg.shape = {N, N, 1};
    cfg.tau = tau;
    cfg.collision = collision;
    auto lat = make_lattice(cfg, p);
    const double k = 2.0 * M_PI / N;
    std::vector<double> rho(static_cast<size_t>(N) * N), u(3 * rho.size(), 0.0);
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x) {
            const long c = lat->index(x, y, 0);
            const double X = x + 0.5, Y = y + 0.5;
            u[3 * c] = U * std::sin(k * X) * std::cos(k * Y);
            u[3 * c + 1] = -U * std::cos(k * X) * std::sin(k * Y);
            // Pressure of the vortex, p = p0 - rho U^2/4 (cos 2kx + cos 2ky), as a density.
            rho[c] = 1.0 - 3.0 * U * U / 4.0 * (std::cos(2 * k * X) + std::cos(2 * k * Y));
        }
    lat->initialize(rho, u);
    auto energy = [&]() {
        std::vector<double> r_, u_;
        lat->macroscopic(r_, u_);
        double e = 0;
        for (size_t c = 0; c < r_.size(); ++c)
            e += r_[c] * (u_[3 * c] * u_[3 * c] + u_[3 * c + 1] * u_[3 * c + 1]);
        return e;
    };
    const double nu_ref = (tau - 0.5) / 3.0;
    // Skip the initial acoustic transient, then fit over about one e-folding of the energy.
    const int t_skip = N * 4;
    const int t_span = static_cast<int>(1.0 / (4.0 * nu_ref * k * k));
    lat->step(t_skip);
    const double e1 = energy();
    lat->step(t_span);
    const double e2 = energy();
    // Velocity ~ exp(-nu |k|^2 t) with |k|^2 = 2 k^2, so E ~ exp(-4 nu k^2 t), k = 2 pi / N.
    const double nu = std::log(e1 / e2) / (4.0 * k * k * t_span);
    CaseResult r;
    r.name = std::string("taylor_green_") + (collision == Collision::TRT ? "trt" : "bgk") +
             (p == Precision::Float ? "_float" : "_double");
    r.quantity = "viscosity from energy decay";
    r.measured = nu;
    r.reference = nu_ref;
    r.rel_error = std::abs(nu - nu_ref) / nu_ref;
    r.tolerance = 0.01;
    r.resolution = std::to_string(N) + "^2";
    r.details.push_back({"mach", U / std::sqrt(D3Q19::cs2)});
    r.details.push_back({"steps", double(t_skip + t_span)});
    r.wall_s = seconds_since(t0);
    return r;
}

CaseResult closed_box_mass(bool full) {
    const auto t0 = Clock::now();
    const int N = full ? 32 : 16;
    const long steps = 10000;
    LatticeConfig cfg;
    cfg.shape = {N, N, N};
    cfg.tau = 0.6;
    cfg.boundary = {Boundary::Wall, Boundary::Wall, Boundary::Wall};
    auto lat = make_lattice(cfg);
    // A density bump and a swirl, so that the walls are hit by waves and shear.
    std::vector<double> rho(static_cast<size_t>(N) * N * N), u(3 * rho.size());
    for (int z = 0; z < N; ++z)
        for (int y = 0; y < N; ++y)
            for (int x = 0; x < N; ++x) {
                const long c = lat->index(x, y, z);
                const double X = (x + 0.5) / N - 0.5, Y = (y + 0.5) / N - 0.5, Z = (z + 0.5) / N - 0.5;
                rho[c] = 1.0 + 0.01 * std::exp(-(X * X + Y * Y + Z * Z) / 0.02);
                u[3 * c] = -0.05 * Y;
                u[3 * c + 1] = 0.05 * X;
                u[3 * c + 2] = 0.02 * std::sin(2 * M_PI * X);
            }
    lat->initialize(rho, u);
    const double m0 = lat->diagnostics().mass;
    lat->step(static_cast<int>(steps));
    const double m1 = lat->diagnostics().mass;
    CaseResult r;
    r.name = "closed_box_mass";
    r.quantity = "relative change of total mass";
    r.measured = std::abs(m1 - m0) / m0;
    r.reference = 0.0;
    r.rel_error = r.measured;
    r.tolerance = 1e-12;
    r.resolution = std::to_string(N) + "^3, 10^4 steps";
    r.details.push_back({"mass_initial", m0});
    r.details.push_back({"mass_final", m1});
    r.wall_s = seconds_since(t0);
    return r;
}

std::vector<CaseResult> all_cases(bool full, void (*progress)(const CaseResult&)) {
    std::vector<CaseResult> out;
    auto add = [&](const CaseResult& r) {
        out.push_back(r);
        if (progress) progress(r);
    };
    add(poiseuille_bgk_convergence(full));
    add(poiseuille_bgk_convergence(full, Precision::Float));
    for (auto& r : poiseuille_trt_exact(full)) add(r);
    add(pressure_channel(full, Collision::BGK));
    add(pressure_channel(full, Collision::TRT));
    add(taylor_green(full, Collision::BGK, Precision::Double));
    add(taylor_green(full, Collision::TRT, Precision::Double));
    add(taylor_green(full, Collision::BGK, Precision::Float));
    add(taylor_green(full, Collision::TRT, Precision::Float));
    add(closed_box_mass(full));
    return out;
}

}  // namespace lbm::validation

namespace lbm::validation {

namespace {

ParticleSet one_sphere(double x, double y, double z, double r) {
    ParticleSet p;
    p.pos = {x, y, z};
    p.radius = {r};
    p.vel = {0, 0, 0};
    p.omega = {0, 0, 0};
    return p;
}

struct ArrayFlow {
    double K = 0, U = 0, force = 0, applied = 0;
    long steps = 0;
};

// Body-force driven flow through a periodic array (one sphere per cube of side L).
ArrayFlow array_flow(int L, double D, Collision col, double tau, double tol,
                     Weighting weighting = Weighting::NobleTorczynski,
                     Precision precision = Precision::Double, SolidRadius radius = SolidRadius::Calibrated,
                     double radius_offset = 0.0, double shift = 0.0, bool relax_covered = LatticeConfig{}.relax_covered_cells,
                     bool skip_interior = false) {
    // A sphere whose hydrodynamic radius would reach half the period (dense arrays at low
    // resolution) would overlap its own image: such arrays are run as 2 x 2 x 2 spheres on a
    // lattice of 2 L (the same flow, the neighbours' overlaps allowed).
    const int copies = (D > L - 1.2) ? 2 : 1, N = copies * L;
    LatticeConfig cfg;
    cfg.shape = {N, N, N};
    cfg.tau = tau;
    cfg.collision = col;
    cfg.weighting = weighting;
    cfg.solid_radius = radius;
    cfg.relax_covered_cells = relax_covered;
    cfg.skip_interior_cells = skip_interior;
    // The forcing that gives a Reynolds number U D / nu of 0.01 at the reference drag
    // (Stokes flow whatever tau; U = f L^3 / (6 pi nu a K))
    const double nu = (tau - 0.5) / 3.0, U_goal = 0.01 * nu / D;
    const double f = U_goal * 6.0 * M_PI * nu * 0.5 * D * stokes_array_reference(std::min(0.95, D / L)) /
                     (double(L) * L * L);
    cfg.body_force = {f, 0, 0};
    auto lat = make_lattice(cfg, precision);
    ParticleSet spheres;
    for (int a = 0; a < copies; ++a)
        for (int b = 0; b < copies; ++b)
            for (int c = 0; c < copies; ++c) {
                const ParticleSet one = one_sphere((a + 0.5) * L + shift, (b + 0.5) * L + shift, (c + 0.5) * L + shift,
                                                   0.5 * D + radius_offset);
                spheres.pos.insert(spheres.pos.end(), one.pos.begin(), one.pos.end());
                spheres.radius.push_back(one.radius[0]);
                spheres.vel.insert(spheres.vel.end(), 3, 0.0);
                spheres.omega.insert(spheres.omega.end(), 3, 0.0);
            }
    lat->set_particles(spheres);
    const auto eps = lat->solid_fraction();
    auto superficial = [&]() {
        std::vector<double> rho, u;
        lat->macroscopic(rho, u);
        double s = 0;
        for (size_t c = 0; c < rho.size(); ++c) s += (1.0 - eps[c]) * u[3 * c];
        return s / (double(N) * N * N);
    };
    // Settled when U changed by at most tol in the last 250 steps and 4 tol in the last 1000
    // (a transient's turning point passes the first test alone); at most 40 L^2 / nu steps.
    std::vector<double> history;
    const double settle = 40.0 * double(L) * L / nu;
    for (;;) {
        lat->step(250);
        const double U = superficial();
        history.push_back(U);
        const size_t n = history.size();
        if (n >= 5 && std::abs(U - history[n - 2]) <= tol * std::abs(U) &&
            std::abs(U - history[n - 5]) <= 4.0 * tol * std::abs(U))
            break;
        if (double(lat->steps_done()) > std::max(2e5, settle)) break;
    }
    ArrayFlow r;
    r.U = superficial();
    r.K = f * double(L) * L * L / (6.0 * M_PI * nu * 0.5 * D * r.U);
    r.force = 0.0;  // the mean force per sphere
    for (int q = 0; q < copies * copies * copies; ++q) r.force += lat->particle_forces()[3 * q] / (copies * copies * copies);
    // Body force put into the fluid per step: f in every fluid cell, f (1 - eps) in coupled
    // cells (the fluid part of the cell).
    double weight = double(eps.size());
    for (size_t c = 0; c < eps.size(); ++c) weight -= std::min(1.0, eps[c]);
    r.applied = f * weight / (copies * copies * copies);
    r.steps = lat->steps_done();
    return r;
}

}  // namespace

double stokes_array_reference(double chi) {
    // chi = (6 c / pi)^(1/3) for solid fraction c: Sangani & Acrivos (1982) for chi <= 0.7,
    // Zick & Homsy (1982, Table 2: c = 0.216, 0.343, 0.45) above.
    static const double X[] = {0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.74442, 0.86845, 0.95058};
    static const double K[] = {1.3881, 1.6999, 2.1518, 2.8420, 3.9738, 6.0042, 7.442, 15.4, 28.1};
    constexpr int n = sizeof(X) / sizeof(X[0]);
    // Lagrange interpolation in log K through the four nearest points (exact at the table
    // entries; log K is smooth where K grows steeply towards contact).
    int k0 = 0;
    while (k0 < n - 4 && chi > X[k0 + 2]) ++k0;
    double s = 0;
    for (int i = k0; i < k0 + 4; ++i) {
        double l = 1;
        for (int j = k0; j < k0 + 4; ++j)
            if (j != i) l *= (chi - X[j]) / (X[i] - X[j]);
        s += l * std::log(K[i]);
    }
    return std::exp(s);
}

CaseResult stokes_array(const ArraySpec& a) {
    const auto t0 = Clock::now();
    const int L = a.L;
    const double D = a.D, chi = D / L;
    // Float cannot resolve a relative change of 1e-6 per 250 steps: stop at 1e-5 there.
    const auto f = array_flow(L, D, a.collision, a.tau, a.precision == Precision::Float ? 1e-5 : 1e-6, a.weighting,
                              a.precision, a.radius, a.radius_offset, a.shift, a.relax_covered,
                              a.skip_interior);
    CaseResult r;
    char nm[160];
    std::snprintf(nm, sizeof nm, "stokes_array_chi%.2f_D%g_%s", chi, D, a.collision == Collision::TRT ? "trt" : "bgk");
    const auto more = [&](const char* fmt, auto... v) {
        std::snprintf(nm + std::strlen(nm), sizeof nm - std::strlen(nm), fmt, v...);
    };
    if (a.tau != 1.0 || a.weighting != Weighting::NobleTorczynski)
        more("_tau%.4g_%s", a.tau, a.weighting == Weighting::Linear ? "linear" : "nt");
    if (a.precision == Precision::Float) more("_float");
    if (a.radius == SolidRadius::Geometric) more("_geometric");
    if (a.radius_offset != 0.0) more("_offset%.4g", a.radius_offset);
    if (a.shift != 0.0) more("_shift%.3g", a.shift);
    if (a.relax_covered != LatticeConfig{}.relax_covered_cells) more(a.relax_covered ? "_relaxcovered" : "_norelax");
    if (a.skip_interior) more("_skip");
    r.name = nm;
    r.quantity = "dimensionless drag K (simple cubic array)";
    r.measured = f.K;
    r.reference = stokes_array_reference(chi);
    r.rel_error = std::abs(f.K - r.reference) / r.reference;
    if (a.tolerance > 0) {
        r.tolerance = a.tolerance;
    } else if (a.radius == SolidRadius::Calibrated && a.weighting == Weighting::NobleTorczynski) {
        // the targets of the calibrated coupling: 10% at 4 cells per diameter, 5% from 6
        r.tolerance = D >= 5.5 ? 0.05 : 0.10;
    } else {
        // the geometric radius under-predicts drag at low resolution (about 10% at 8
        // cells per diameter, 13-26% at 6, 26-45% at 4): 5% is reached at 16 cells
        r.tolerance = D >= 16 ? 0.05 : (D >= 12 ? 0.10 : (D >= 7.5 ? 0.25 : (D >= 5.5 ? 0.3 : 0.5)));
    }
    char dtxt[32];
    std::snprintf(dtxt, sizeof dtxt, "%g", D);
    r.resolution = std::string(dtxt) + " cells per diameter, L = " + std::to_string(L);
    r.details.push_back({"chi", chi});
    r.details.push_back({"solid_fraction", M_PI / 6.0 * chi * chi * chi});
    r.details.push_back({"cells_per_diameter", D});
    r.details.push_back({"tau", a.tau});
    r.details.push_back({"K_over_reference", f.K / r.reference});
    r.details.push_back({"superficial_velocity", f.U});
    r.details.push_back({"steps", double(f.steps)});
    r.wall_s = seconds_since(t0);
    return r;
}

CaseResult stokes_array(double chi, int D, Collision col, double tau, Weighting weighting,
                        Precision precision) {
    ArraySpec a;
    a.L = static_cast<int>(std::lround(D / chi));
    a.D = D;
    a.collision = col;
    a.tau = tau;
    a.weighting = weighting;
    a.precision = precision;
    return stokes_array(a);
}

CaseResult momentum_balance(Collision col) {
    const auto t0 = Clock::now();
    const auto a = array_flow(24, 12, col, 0.8, 1e-7);
    CaseResult r;
    r.name = std::string("momentum_balance_") + (col == Collision::TRT ? "trt" : "bgk");
    r.quantity = "force on spheres vs body force on fluid";
    r.measured = a.force;
    r.reference = a.applied;
    r.rel_error = std::abs(a.force - a.applied) / a.applied;
    r.tolerance = 0.005;
    r.resolution = "D = 12, L = 24";
    r.details.push_back({"steps", double(a.steps)});
    r.wall_s = seconds_since(t0);
    return r;
}

CaseResult rotating_sphere(int D, bool full) {
    const auto t0 = Clock::now();
    const double tau = 1.0, nu = (tau - 0.5) / 3.0;
    const double a = 0.5 * D, omega = 0.01 / a;  // surface speed 0.01
    std::vector<int> Ls = {2 * D, 3 * D};
    if (full) Ls.push_back(4 * D);
    std::vector<double> x, y;
    CaseResult r;
    for (int L : Ls) {
        LatticeConfig cfg;
        cfg.shape = {L, L, L};
        cfg.tau = tau;
        auto lat = make_lattice(cfg);
        auto p = one_sphere(0.5 * L, 0.5 * L, 0.5 * L, a);
        p.omega = {0, 0, omega};
        lat->set_particles(p);
        // The torque settles within a few a^2/nu; step until it changes by < 1e-4.
        double T_old = 0, T = 0;
        for (int k = 0; k < 400; ++k) {
            lat->step(100);
            T = lat->particle_torques()[2];
            if (k > 2 && std::abs(T - T_old) < 1e-4 * std::abs(T)) break;
            T_old = T;
        }
        const double ratio = -T / (8.0 * M_PI * nu * a * a * a * omega);
        r.details.push_back({"torque_ratio_L" + std::to_string(L), ratio});
        x.push_back(std::pow(a / L, 3));
        y.push_back(ratio);
    }
    // Least-squares line in (a/L)^3; its intercept is the unbounded value.
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (size_t k = 0; k < x.size(); ++k) {
        sx += x[k];
        sy += y[k];
        sxx += x[k] * x[k];
        sxy += x[k] * y[k];
    }
    const double n = double(x.size());
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    const double intercept = (sy - slope * sx) / n;
    r.name = "rotating_sphere_D" + std::to_string(D);
    r.quantity = "torque / (8 pi mu a^3 omega), extrapolated";
    r.measured = intercept;
    r.reference = 1.0;
    r.rel_error = std::abs(intercept - 1.0);
    r.tolerance = 0.05;
    r.resolution = std::to_string(D) + " cells per diameter";
    r.details.push_back({"slope_in_(a/L)^3", slope});
    r.wall_s = seconds_since(t0);
    return r;
}

std::vector<CaseResult> galilean_invariance(int D) {
    const auto t0 = Clock::now();
    const double U = 0.02, a = 0.5 * D;
    const int L = 2 * D;
    const int steps = 30 * D;  // the sphere crosses 0.6 D cells
    auto run = [&](bool moving) {
        LatticeConfig cfg;
        cfg.shape = {int(1.5 * L), L, L};
        cfg.tau = 0.8;
        cfg.collision = Collision::TRT;
        auto lat = make_lattice(cfg);
        std::vector<double> u(3 * static_cast<size_t>(lat->cells()), 0.0);
        if (!moving)
            for (size_t c = 0; c < u.size(); c += 3) u[c] = -U;
        lat->initialize({}, u);
        const double y0 = 0.5 * L + 0.123, z0 = 0.5 * L + 0.321;
        double x = 0.3 * L + 0.37;
        auto p = one_sphere(x, y0, z0, a);
        if (moving) p.vel = {U, 0, 0};
        lat->set_particles(p);
        std::vector<double> F;
        for (int s = 0; s < steps; ++s) {
            lat->step(1);
            F.push_back(lat->particle_forces()[0]);
            if (moving) {
                x += U;
                p.pos[0] = x;
                lat->set_particles(p);
            }
        }
        return F;
    };
    const auto Fm = run(true), Ff = run(false);
    // Compare after the initial impulse has passed (first third of the run).
    double sm = 0, sf = 0, sd = 0, sdd = 0;
    int n = 0;
    for (size_t k = Fm.size() / 3; k < Fm.size(); ++k) {
        sm += Fm[k];
        sf += Ff[k];
        const double d = Fm[k] - Ff[k];
        sd += d;
        sdd += d * d;
        ++n;
    }
    sm /= n;
    sf /= n;
    const double mean_d = sd / n;
    const double std_d = std::sqrt(std::max(0.0, sdd / n - mean_d * mean_d));
    CaseResult r1;
    r1.name = "galilean_mean_drag_D" + std::to_string(D);
    r1.quantity = "mean drag, moving sphere vs moving fluid";
    r1.measured = sm;
    r1.reference = sf;
    r1.rel_error = std::abs(sm - sf) / std::abs(sf);
    r1.tolerance = 0.02;
    r1.resolution = std::to_string(D) + " cells per diameter";
    r1.details.push_back({"steps", double(steps)});
    r1.details.push_back({"cells_crossed", U * steps});
    CaseResult r2 = r1;
    r2.name = "galilean_force_fluctuation_D" + std::to_string(D);
    r2.quantity = "std of drag difference / mean drag";
    r2.measured = std_d / std::abs(sf);
    r2.reference = 0.0;
    r2.rel_error = r2.measured;
    r2.tolerance = D >= 16 ? 0.02 : 0.05;
    r1.wall_s = r2.wall_s = seconds_since(t0);
    return {r1, r2};
}

std::vector<CaseResult> low_resolution_drag(bool full, void (*progress)(const CaseResult&)) {
    std::vector<CaseResult> out;
    auto add = [&](const CaseResult& r) {
        out.push_back(r);
        if (progress) progress(r);
    };
    // chi = D / L: Sangani & Acrivos at 0.3, 0.5, 0.7 (L = D / chi rounded), Zick & Homsy's
    // solid fractions 0.216 and 0.343 exactly (D = chi L for the L nearest D / chi).
    struct Array {
        double chi;
        bool exact;
    };
    const Array sa3{0.3, false}, sa5{0.5, false}, sa7{0.7, false};
    const Array zh216{0.74442, true}, zh343{0.86845, true};
    const auto run = [&](Array a, int D, double tau, Collision col, Precision p, SolidRadius radius,
                         bool relax = LatticeConfig{}.relax_covered_cells) {
        ArraySpec s;
        s.relax_covered = relax;
        s.L = int(std::lround(D / a.chi));
        s.D = a.exact ? a.chi * s.L : double(D);
        s.tau = tau;
        s.collision = col;
        s.precision = p;
        s.radius = radius;
        add(stokes_array(s));
    };
    if (!full) {
        for (int D : {4, 6, 8}) run(sa5, D, 1.0, Collision::TRT, Precision::Double, SolidRadius::Calibrated);
        return out;
    }
    for (int D : {4, 6, 8}) {
        for (double tau : {0.6, 1.0, 1.5})
            for (Array a : {sa3, sa5, sa7, zh216, zh343})
                run(a, D, tau, Collision::TRT, Precision::Double, SolidRadius::Calibrated);
        // tau -> 1/2 (the offset held at its tau = 0.51 value): the flow settles slowly there,
        // so on the smaller arrays
        for (Array a : {sa7, zh216, zh343}) run(a, D, 0.5001, Collision::TRT, Precision::Double, SolidRadius::Calibrated);
        if (D < 8) run(sa5, D, 0.5001, Collision::TRT, Precision::Double, SolidRadius::Calibrated);
        for (double tau : {0.6, 1.0})
            for (Array a : {sa5, zh343}) run(a, D, tau, Collision::TRT, Precision::Float, SolidRadius::Calibrated);
        for (double tau : {0.6, 1.0}) run(sa5, D, tau, Collision::BGK, Precision::Double, SolidRadius::Calibrated);
        // beside it: the calibrated radius without relax_covered_cells, and the geometric radius
        // without it (the coupling before calibration)
        for (Array a : {sa3, sa5, sa7}) {
            run(a, D, 1.0, Collision::TRT, Precision::Double, SolidRadius::Calibrated, false);
            run(a, D, 1.0, Collision::TRT, Precision::Double, SolidRadius::Geometric, false);
        }
    }
    return out;
}

std::vector<CaseResult> sphere_cases(bool full, void (*progress)(const CaseResult&)) {
    std::vector<CaseResult> out;
    auto add = [&](const CaseResult& r) {
        out.push_back(r);
        if (progress) progress(r);
    };
    if (full) {
        const std::vector<std::pair<double, std::vector<int>>> table = {
            {0.4, {8, 12, 16}}, {0.5, {8, 12, 16, 24}}, {0.6, {6, 12, 18}}};
        for (const auto& [chi, Ds] : table)
            for (int D : Ds)
                for (Collision col : {Collision::BGK, Collision::TRT}) add(stokes_array(chi, D, col));
    } else {
        add(stokes_array(0.5, 16, Collision::BGK));
        add(stokes_array(0.5, 16, Collision::TRT));
    }
    for (const auto& r : low_resolution_drag(full, progress)) out.push_back(r);
    add(momentum_balance(Collision::BGK));
    add(momentum_balance(Collision::TRT));
    add(rotating_sphere(16, full));
    add(rotating_sphere(8, full));
    for (const auto& r : galilean_invariance(16)) add(r);
    return out;
}

}  // namespace lbm::validation
