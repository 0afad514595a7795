// Lattice update rate against the machine's measured memory bandwidth, all in one run so that the
// ratios are meaningful on a shared, noisy machine.
//
// For 1 and 2 threads: a STREAM-like triad (best of 5), then the lattice update in MLUPS for
//   plain    an N^3 periodic box of fluid, and
//   packing  the same box holding the dense binary packing of bench/packing.hpp (partially
//            saturated cells, NT weighting, interior cells updated),
//   cached   plain fluid on 256 x 4 x 4 cells, small enough to stay in the caches (the compute
//            ceiling of the update, without memory traffic),
//   plain-nostream  plain, with normal instead of streaming stores (what streaming buys),
//   plain-walls, packing-walls  plain and packing in a box with wall faces on every axis
//            instead of periodic ones (the YADE engine's default boundaries),
//   plain-les, packing-les  plain and packing with the Smagorinsky subgrid model (C = 0.17),
// in double and float, BGK and TRT (tau = 0.8, body force 1e-6 along x). Each configuration is
// timed over `steps` steps (cached: as many cell updates), best of 9 repetitions interleaved with
// the others. The triad is measured with normal and with streaming stores; the roofline is the
// faster of the two.
// Effective bandwidth = bytes per cell update x MLUPS, with the minimum D3Q19 traffic of
// 2 x 19 values per cell update (304 B in double, 152 B in float); the roofline fraction is that
// over the triad bandwidth at the same thread count.
//
// Usage: lbm_bench [N] [steps]   (defaults 120 and 6; N >= 40, steps >= 1)
// Writes a table to stdout and out/bench/lbm.json (one record per configuration).
#include <algorithm>
#include <array>
#include <cstdint>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "lbm/lattice.hpp"
#if defined(__AVX__)
#include <immintrin.h>
#endif
#include "packing.hpp"

namespace {

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One pass of a = b + 3 c over n elements (a multiple of 8), a 64-byte aligned and written with
// streaming stores, in the widest SIMD vectors of the build (plain stores without AVX).
void streaming_triad(double* a, const double* b, const double* c, long n) {
#if defined(__AVX512F__)
    constexpr int W = 8;
    const auto lanes = [](double* p, const double* x, const double* y) {
        _mm512_stream_pd(p, _mm512_add_pd(_mm512_loadu_pd(x), _mm512_mul_pd(_mm512_set1_pd(3.0), _mm512_loadu_pd(y))));
    };
#elif defined(__AVX__)
    constexpr int W = 4;
    const auto lanes = [](double* p, const double* x, const double* y) {
        _mm256_stream_pd(p, _mm256_add_pd(_mm256_loadu_pd(x), _mm256_mul_pd(_mm256_set1_pd(3.0), _mm256_loadu_pd(y))));
    };
#else
    constexpr int W = 1;
    const auto lanes = [](double* p, const double* x, const double* y) { *p = *x + 3.0 * *y; };
#endif
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; i += W) lanes(a + i, b + i, c + i);
#if defined(__AVX__)
    _mm_sfence();
#endif
}

// The machine the rates were measured on: the CPU model (/proc/cpuinfo) and cpu0's caches (sysfs,
// level, type and size of each, e.g. "L1d 48K, L1i 32K, L2 1024K, L3 32768K"), so that figures
// from different hosts can be told apart. Characters that JSON would need escaped are dropped.
struct Host {
    std::string cpu = "unknown", caches = "unknown";
};

std::string json_safe(std::string v) {
    std::string out;
    for (char c : v)
        if (c != '"' && c != '\\' && static_cast<unsigned char>(c) >= 0x20) out += c;
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out;
}

std::string read_word(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "r");
    if (!f) return "";
    char buf[128] = {0};
    const bool ok = std::fscanf(f, "%127s", buf) == 1;
    std::fclose(f);
    return ok ? buf : "";
}

Host this_host() {
    Host h;
    if (std::FILE* f = std::fopen("/proc/cpuinfo", "r")) {
        // the first processor's "model name", "cpu family" and "model"
        char line[512];
        std::string name, family, model;
        while (std::fgets(line, sizeof line, f) && !(line[0] == '\n' && !name.empty())) {
            const char* colon = std::strchr(line, ':');
            if (!colon) continue;
            std::string value = json_safe(std::string(colon + 1 + (colon[1] == ' ')));
            while (!value.empty() && value.back() == '\n') value.pop_back();
            if (std::strncmp(line, "model name", 10) == 0) name = value;
            else if (std::strncmp(line, "cpu family", 10) == 0) family = value;
            else if (std::strncmp(line, "model", 5) == 0 && (line[5] == '\t' || line[5] == ' ')) model = value;
        }
        std::fclose(f);
        if (!name.empty()) h.cpu = name + (family.empty() ? "" : ", family " + family) + (model.empty() ? "" : ", model " + model);
    }
    std::string caches;
    for (int k = 0; k < 8; ++k) {
        const std::string dir = "/sys/devices/system/cpu/cpu0/cache/index" + std::to_string(k) + "/";
        const std::string level = read_word(dir + "level"), type = read_word(dir + "type"), size = read_word(dir + "size");
        if (level.empty() || size.empty()) break;
        const std::string kind = type == "Data" ? "d" : (type == "Instruction" ? "i" : "");
        caches += (caches.empty() ? "" : ", ") + ("L" + level + kind + " " + size);
    }
    if (!caches.empty()) h.caches = json_safe(caches);
    return h;
}

// Triad a = b + s c over arrays much larger than the caches (3 x 256 MiB), 3 x 8 B per element,
// best of 5; with `streaming`, a is written with streaming stores (no write-allocate read of a),
// as STREAM is usually built and as the lattice sweep writes its large arrays.
double triad_gb_per_s(bool streaming) {
    const size_t n = size_t(1) << 25;
    std::vector<double> a(n + 8, 0.0), b(n, 1.0), c(n, 2.0);
    // 64-byte aligned start of a for the streaming stores
    double* pa = a.data() + ((64 - reinterpret_cast<std::uintptr_t>(a.data()) % 64) % 64) / 8;
    double best = 0;
    for (int rep = 0; rep < 5; ++rep) {
        const double t0 = now();
        if (streaming) {
            streaming_triad(pa, b.data(), c.data(), long(n));
        } else {
#pragma omp parallel for schedule(static)
            for (long i = 0; i < long(n); ++i) pa[i] = b[size_t(i)] + 3.0 * c[size_t(i)];
        }
        const double t = now() - t0;
        best = std::max(best, 3.0 * 8.0 * double(n) / t / 1e9);
    }
    if (pa[n / 2] != 7.0) std::abort();
    return best;
}

struct Config {
    std::string kase;
    lbm::Precision prec;
    lbm::Collision col;
    int threads;
    std::unique_ptr<lbm::LatticeBase> lat;
    double best_s = 1e300;
    double lat_pop_bytes = 0, lat_bytes = 0;  // the lattice's population arrays and all it holds
};

const char* name(lbm::Precision p) { return p == lbm::Precision::Double ? "double" : "float"; }
const char* name(lbm::Collision c) { return c == lbm::Collision::BGK ? "bgk" : "trt"; }

bool parse(const char* s, int& out, int lo) {
    char* end = nullptr;
    const long v = std::strtol(s, &end, 10);
    if (end == s || *end != '\0' || v < lo || v > 100000) return false;
    out = int(v);
    return true;
}

}  // namespace

// -inplace: one population array streamed in place (SweepOptions::in_place).
constexpr const char* kCases[] = {"plain",         "packing",         "cached",          "plain-nostream",
                                   "plain-walls",   "packing-walls",   "plain-les",       "packing-les",
                                   "plain-inplace", "packing-inplace", "plain-walls-inplace",
                                   "packing-walls-inplace"};

bool ends_with(const std::string& s, const char* t) {
    const std::string e(t);
    return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

int main(int argc, char** argv) {
    int N = 120, steps = 6;
    std::string only;  // comma-separated cases (all by default)
    if ((argc > 1 && !parse(argv[1], N, 40)) || (argc > 2 && !parse(argv[2], steps, 1)) || argc > 4) {
        std::fprintf(stderr, "usage: %s [N >= 40, default 120] [steps >= 1, default 6] [case,case,... (default all)]\n",
                     argv[0]);
        return 2;
    }
    if (argc > 3) {
        only = "," + std::string(argv[3]) + ",";
        for (size_t a = 1, b; a < only.size(); a = b + 1) {
            b = only.find(',', a);
            const std::string k = only.substr(a, b - a);
            if (!k.empty() && std::find(std::begin(kCases), std::end(kCases), k) == std::end(kCases)) {
                std::fprintf(stderr, "lbm_bench: case '%s' is not one of the cases (plain, packing, cached, "
                                     "plain-nostream, the -walls, -les and -inplace variants)\n", k.c_str());
                return 2;
            }
        }
    }
    const int max_threads = std::max(1, lbm::num_threads());
    std::vector<int> thread_counts = {1};
    if (max_threads >= 2) thread_counts.push_back(2);
    const double cells = double(N) * N * N;
    const auto pk = yadelbm_bench::make_packing(N);
    constexpr int kReps = 9;
    // 'cached': plain fluid on 256 x 4 x 4 cells, whose two population arrays (1.2 MB in double)
    // stay in the caches: the update rate without memory traffic, i.e. the compute ceiling.
    const std::array<int, 3> cached_shape = {256, 4, 4};
    const double cached_cells = 256.0 * 4 * 4;
    const int cached_steps = std::max(1, int(steps * cells / cached_cells));
    std::printf("lbm_bench: %d^3 = %.0f cells, %d steps per repetition, best of 9; packing: %ld coarse + "
                "%ld fine spheres\n",
                N, cells, steps, pk.n_coarse, pk.n_fine);
    std::vector<double> bw(3, 0.0), bw_plain(3, 0.0), bw_stream(3, 0.0);
    std::vector<Config> cfgs;
    for (int t : thread_counts)
        for (const char* kase : kCases)
            if (only.empty() || only.find("," + std::string(kase) + ",") != std::string::npos)
            for (auto p : {lbm::Precision::Double, lbm::Precision::Float})
                for (auto c : {lbm::Collision::BGK, lbm::Collision::TRT}) {
                    Config k{kase, p, c, t, nullptr};
                    cfgs.push_back(std::move(k));
                }
    // Lattices are built once per (case, precision, collision) and shared by the thread counts.
    std::vector<std::unique_ptr<lbm::LatticeBase>> lats;
    auto lattice_for = [&](const Config& k) -> lbm::LatticeBase* {
        size_t kind = 0;
        while (k.kase != kCases[kind]) ++kind;
        const size_t idx = 4 * kind + (k.prec == lbm::Precision::Float ? 2 : 0) + (k.col == lbm::Collision::TRT ? 1 : 0);
        if (lats.size() < 4 * std::size(kCases)) lats.resize(4 * std::size(kCases));
        if (!lats[idx]) {
            lbm::LatticeConfig cfg;
            cfg.shape = k.kase == "cached" ? cached_shape : std::array<int, 3>{N, N, N};
            cfg.tau = 0.8;
            cfg.collision = k.col;
            cfg.body_force = {1e-6, 0, 0};
            cfg.skip_interior_cells = false;
            if (k.kase == "plain-nostream") cfg.sweep.streaming_stores = 0;
            const bool walls = k.kase.find("-walls") != std::string::npos;
            if (walls) cfg.boundary = {lbm::Boundary::Wall, lbm::Boundary::Wall, lbm::Boundary::Wall};
            if (ends_with(k.kase, "-les")) cfg.smagorinsky = 0.17;
            cfg.sweep.in_place = ends_with(k.kase, "-inplace");
            lats[idx] = lbm::make_lattice(cfg, k.prec);
            if (k.kase.rfind("packing", 0) == 0) lats[idx]->set_particles(pk.set);
            lats[idx]->step(1);
        }
        return lats[idx].get();
    };
    for (int rep = 0; rep < kReps; ++rep) {
        for (int t : thread_counts) {
            lbm::set_num_threads(t);
            bw_plain[size_t(t)] = std::max(bw_plain[size_t(t)], triad_gb_per_s(false));
            bw_stream[size_t(t)] = std::max(bw_stream[size_t(t)], triad_gb_per_s(true));
            // the roofline: the faster of the two triads (the stricter bound)
            bw[size_t(t)] = std::max(bw_plain[size_t(t)], bw_stream[size_t(t)]);
        }
        for (auto& k : cfgs) {
            lbm::set_num_threads(k.threads);
            lbm::LatticeBase* lat = lattice_for(k);
            const int n = k.kase == "cached" ? cached_steps : steps;
            const double t0 = now();
            lat->step(n);
            k.best_s = std::min(k.best_s, (now() - t0) / n);
            k.lat_pop_bytes = lat->population_bytes();
            k.lat_bytes = lat->memory_bytes();
        }
    }
    lbm::set_num_threads(max_threads);
    const Host host = this_host();
    std::printf("host: %s; caches %s\n", host.cpu.c_str(), host.caches.c_str());
    std::filesystem::create_directories("out/bench");
    std::FILE* f = std::fopen("out/bench/lbm.json", "w");
    if (!f) {
        std::fprintf(stderr, "lbm_bench: cannot write out/bench/lbm.json\n");
        return 1;
    }
    std::fprintf(f, "[\n");
    std::printf("%-14s %-6s %-4s %7s %9s %9s %12s %9s\n", "case", "prec", "col", "threads", "MLUPS",
                "GB/s", "triad GB/s", "roofline");
    for (size_t i = 0; i < cfgs.size(); ++i) {
        const auto& k = cfgs[i];
        const double kcells = k.kase == "cached" ? cached_cells : cells;
        const double mlups = kcells / k.best_s / 1e6;
        const double bytes = 2.0 * 19.0 * (k.prec == lbm::Precision::Double ? 8.0 : 4.0);
        const double gbs = bytes * mlups / 1e3;
        const double roof = gbs / bw[size_t(k.threads)];
        std::printf("%-14s %-6s %-4s %7d %9.1f %9.2f %12.2f %9.3f\n", k.kase.c_str(), name(k.prec), name(k.col),
                    k.threads, mlups, gbs, bw[size_t(k.threads)], roof);
        std::fprintf(f,
                     "  {\"case\": \"%s\", \"precision\": \"%s\", \"collision\": \"%s\", \"threads\": %d, "
                     "\"cells\": %.0f, \"mlups\": %.4g, \"bytes_per_cell_update\": %.0f, \"gb_per_s\": %.4g, "
                     "\"bandwidth_gb_per_s\": %.4g, \"roofline_fraction\": %.4g, \"seconds_per_step\": %.5g, "
                     "\"triad_gb_per_s\": %.4g, \"triad_streaming_gb_per_s\": %.4g, "
                     "\"coarse\": %ld, \"fines\": %ld, \"population_bytes_per_cell\": %.4g, "
                     "\"memory_bytes_per_cell\": %.4g, \"cpu_model\": \"%s\", \"caches\": \"%s\"}%s\n",
                     k.kase.c_str(), name(k.prec), name(k.col), k.threads, kcells, mlups, bytes, gbs,
                     bw[size_t(k.threads)], roof, k.best_s, bw_plain[size_t(k.threads)],
                     bw_stream[size_t(k.threads)], k.kase.rfind("packing", 0) == 0 ? pk.n_coarse : 0L,
                     k.kase.rfind("packing", 0) == 0 ? pk.n_fine : 0L, k.lat_pop_bytes / kcells, k.lat_bytes / kcells,
                     host.cpu.c_str(), host.caches.c_str(),
                     i + 1 < cfgs.size() ? "," : "");
    }
    std::fprintf(f, "]\n");
    std::fclose(f);
    std::printf("wrote out/bench/lbm.json\n");
    return 0;
}
