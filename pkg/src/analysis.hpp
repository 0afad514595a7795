// Detachment indicators of the paper (Eqs. 13-16), on plain arrays: no Python, no YADE.
//
//  - tmsd / loglog_fit:      the mean squared displacement of a set of particles (Eq. 13) and the
//                            exponent of its power law over a time window.
//  - sliding_index:          the sliding index P of one contact of a particle p pushed along the
//                            fluid force direction m (Eq. 16).
//  - particle_index:         Delta = #(P > 0) - #(P < 0), the loaded-contact number CN and the
//                            contact ratio CR (Eq. 15) of one particle.
//  - particle_indices:       the same for many particles at once (contacts in CSR form),
//                            OpenMP-parallel over particles, writing into caller-owned buffers.
//
// Conventions (doc/detachment.md has the derivation and the mapping from YADE):
//  - Every force of a Contact acts ON the particle p; normal_p_to_q points FROM p TOWARDS the
//    neighbour q. A loaded (compressive) contact has fn_on_p pointing from q to p, i.e.
//    N = -fn_on_p . n > 0.
//  - Only the normal component of fn_on_p and the tangential component of ft_on_p are used
//    (YADE's forces are exactly normal / tangential up to round-off).
//  - Vectors given as directions (normal_p_to_q, m) are normalised here; a zero vector is bad
//    input.
//  - No function returns NaN. Degenerate cases return the documented value and set a flag:
//      unloaded contact (N <= fn_min):  P = 0, kUnloaded, excluded from Delta, CN and CR;
//      |Ft| == 0:                       P = -kt |m_t| / (tanphi N) (one-sided limit), kUnsheared;
//      |Ft| >= tanphi N (1 - tol):      P as usual, kSliding;
//      |F_fluid| == 0 (batch only):     P = 0, kNoDirection, CR = +infinity if CN > 0.
//  - Bad input throws InputError (a std::invalid_argument) whose message names the argument, the
//    value given and the allowed range.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace yadelbm::analysis {

using Vec3 = std::array<double, 3>;

class InputError : public std::invalid_argument {
public:
    explicit InputError(const std::string& what) : std::invalid_argument(what) {}
};

// One contact of particle p with a neighbour q, as seen from p.
struct Contact {
    Vec3 fn_on_p{};        // normal contact force acting on p (points from q to p when loaded)
    Vec3 ft_on_p{};        // tangential contact force acting on p
    Vec3 normal_p_to_q{};  // contact normal from p towards q (any nonzero length)
    double kn = 0.0;       // current (tangent) normal stiffness, >= 0
    double kt = 0.0;       // current tangential stiffness, >= 0
    double tanphi = 0.0;   // friction coefficient tan(phi), > 0
};

// Per-contact flags (bits; a loaded, regular contact is kLoaded = 0).
using ContactState = std::uint8_t;
inline constexpr ContactState kLoaded = 0;
inline constexpr ContactState kUnloaded = 1;     // N <= fn_min: no P, not counted
inline constexpr ContactState kSliding = 2;      // |Ft| >= tanphi N (1 - sliding_tol)
inline constexpr ContactState kUnsheared = 4;    // |Ft| == 0: the one-sided limit of P was used
inline constexpr ContactState kNoDirection = 8;  // zero fluid force: direction m undefined, P = 0

struct IndexOptions {
    double fn_min = 0.0;         // contacts with N <= fn_min are unloaded (force units, >= 0)
    double sliding_tol = 1e-9;   // relative tolerance of the sliding test, in [0, 1)
};

// Sliding index P (Eq. 16) of contact c when p is pushed along m (any nonzero length; normalised).
// Writes the contact's flags to *state when state is not null.
double sliding_index(const Contact& c, const Vec3& m, ContactState* state = nullptr,
                     const IndexOptions& opt = {});

// Friction mobilisation xi = |Ft| / (tanphi N) of a loaded contact (0 for an unloaded one).
double mobilisation(const Contact& c, const IndexOptions& opt = {});

struct ParticleIndex {
    int delta = 0;     // #(P > 0) - #(P < 0) over the loaded contacts
    int cn = 0;        // number of loaded contacts
    int unloaded = 0;  // number of unloaded contacts (not in delta, cn, cr)
    int sliding = 0;   // number of loaded contacts flagged kSliding
    double cr = 0.0;   // contact ratio (Eq. 15); 0 without loaded contact, +inf if |F_fluid| = 0
};

// Delta, CN and CR of one particle from its contacts and the fluid force acting on it.
// p_out / state_out, when not null, receive P and the flags of each contact (contacts.size()).
ParticleIndex particle_index(const std::vector<Contact>& contacts, const Vec3& fluid_force,
                             const IndexOptions& opt = {}, double* p_out = nullptr,
                             ContactState* state_out = nullptr);

// Caller-owned output buffers of particle_indices; any pointer may be null (not written).
// Per particle (n_particles): delta, cn, unloaded, sliding, cr. Per contact (n_contacts): p, state.
struct BatchOutput {
    int* delta = nullptr;
    int* cn = nullptr;
    int* unloaded = nullptr;
    int* sliding = nullptr;
    double* cr = nullptr;
    double* p = nullptr;
    ContactState* state = nullptr;
};

// Many particles at once. The contacts of particle i are contacts[offsets[i] .. offsets[i+1]),
// offsets has n_particles + 1 entries, offsets[0] = 0, non-decreasing, offsets[n] = n_contacts.
// fluid_force has n_particles entries. Validates everything first (InputError naming the first
// bad entry: "kn[17]", "fluid_force[3]", "offsets[5]", ...), then fills the buffers in an OpenMP
// loop over particles. Allocates nothing.
void particle_indices(const std::int64_t* offsets, std::size_t n_particles,
                      const Contact* contacts, std::size_t n_contacts, const Vec3* fluid_force,
                      const BatchOutput& out, const IndexOptions& opt = {});

// Owning results, reusable from one call to the next (no allocation once the sizes are reached).
struct BatchResult {
    std::vector<int> delta, cn, unloaded, sliding;
    std::vector<double> cr, p;
    std::vector<ContactState> state;
};

void particle_indices(const std::vector<std::int64_t>& offsets,
                      const std::vector<Contact>& contacts, const std::vector<Vec3>& fluid_force,
                      BatchResult& result, const IndexOptions& opt = {});

// TMSD (Eq. 13): out[t] = (1/N) sum_j |r_j(t) - r_j(0)|^2 for t = 0 .. n_times-1, from positions
// stored as [t][j][k] (C order, n_times x n_particles x 3). Needs n_times, n_particles >= 1 and
// finite positions.
void tmsd(const double* positions, std::size_t n_times, std::size_t n_particles, double* out);
std::vector<double> tmsd(const std::vector<double>& positions, std::size_t n_times,
                         std::size_t n_particles);

// Least-squares line log y = slope log t + intercept over the points with t > 0 and
// t_min <= t <= t_max. t and y must be finite, y > 0 inside the window, and the window must hold
// at least two distinct times.
struct LogLogFit {
    double slope = 0.0;
    double intercept = 0.0;
    std::size_t points = 0;
};

LogLogFit loglog_fit(const double* t, const double* y, std::size_t n, double t_min, double t_max);
double loglog_slope(const std::vector<double>& t, const std::vector<double>& y, double t_min,
                    double t_max);

}  // namespace yadelbm::analysis
