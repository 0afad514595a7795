// Runs the validation cases and writes one JSON file per case.
// Usage: lbm_validate [--quick] [--low-resolution] [--stokes CHI D | --array L D] [--tau T] [--weighting nt|linear]
//                     [--precision double|float] [--collision bgk|trt|both]
//                     [--radius calibrated|geometric] [--radius-offset X] [--shift S]
//                     [--relax-covered on|off] [--skip-interior] [OUTDIR]
//   (default: full mode, all cases, OUTDIR = out/validation); --stokes runs only the periodic
//   array drag at solid fraction CHI = D/L and D cells per diameter, for BGK and TRT; --array
//   the same on an L^3 lattice with a sphere of diameter D (any real D), the radius model and
//   offset given, the sphere's centre shifted by S cells along each axis; --low-resolution
//   only the drag cases at 4, 6 and 8 cells per diameter (low_resolution_drag).
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>

#include "cases.hpp"

int main(int argc, char** argv) {
    bool full = true;
    std::string outdir = "out/validation";
    double stokes_chi = 0;
    int stokes_d = 0;
    double stokes_tau = 1.0;
    lbm::Weighting stokes_w = lbm::Weighting::NobleTorczynski;
    lbm::Precision stokes_p = lbm::Precision::Double;
    std::string stokes_col = "both";
    lbm::validation::ArraySpec spec;  // --array L D
    bool array_mode = false;
    bool low_resolution = false;  // only the drag at 4-8 cells per diameter
    for (int k = 1; k < argc; ++k) {
        if (std::strcmp(argv[k], "--quick") == 0)
            full = false;
        else if (std::strcmp(argv[k], "--low-resolution") == 0)
            low_resolution = true;
        else if (std::strcmp(argv[k], "--stokes") == 0 && k + 2 < argc) {
            stokes_chi = std::atof(argv[++k]);
            stokes_d = std::atoi(argv[++k]);
            if (!(stokes_chi >= 0.2 && stokes_chi <= 0.7) || stokes_d < 4) {
                std::fprintf(stderr, "--stokes CHI D: CHI in [0.2, 0.7], D >= 4 cells\n");
                return 2;
            }
        } else if (std::strcmp(argv[k], "--array") == 0 && k + 2 < argc) {
            spec.L = std::atoi(argv[++k]);
            spec.D = std::atof(argv[++k]);
            array_mode = true;
            if (!(spec.L >= 3 && spec.L <= 400) || !(spec.D >= 1.0 && spec.D <= 0.96 * spec.L)) {
                std::fprintf(stderr, "--array L D: L in [3, 400] cells, D in [1, 0.96 L] cells\n");
                return 2;
            }
        } else if (std::strcmp(argv[k], "--radius") == 0 && k + 1 < argc) {
            const std::string w = argv[++k];
            if (w != "calibrated" && w != "geometric") {
                std::fprintf(stderr, "--radius: 'calibrated' or 'geometric', not '%s'\n", w.c_str());
                return 2;
            }
            spec.radius = w == "calibrated" ? lbm::SolidRadius::Calibrated : lbm::SolidRadius::Geometric;
        } else if (std::strcmp(argv[k], "--radius-offset") == 0 && k + 1 < argc) {
            spec.radius_offset = std::atof(argv[++k]);
            if (!(std::abs(spec.radius_offset) <= 2.0)) {
                std::fprintf(stderr, "--radius-offset X: X in [-2, 2] cells\n");
                return 2;
            }
        } else if (std::strcmp(argv[k], "--relax-covered") == 0 && k + 1 < argc) {
            const std::string w = argv[++k];
            if (w != "on" && w != "off") {
                std::fprintf(stderr, "--relax-covered: 'on' or 'off', not '%s'\n", w.c_str());
                return 2;
            }
            spec.relax_covered = w == "on";
        } else if (std::strcmp(argv[k], "--skip-interior") == 0) {
            spec.skip_interior = true;
        } else if (std::strcmp(argv[k], "--shift") == 0 && k + 1 < argc) {
            spec.shift = std::atof(argv[++k]);
            if (!(std::abs(spec.shift) <= 0.5)) {
                std::fprintf(stderr, "--shift S: S in [-0.5, 0.5] cells\n");
                return 2;
            }
        } else if (std::strcmp(argv[k], "--tau") == 0 && k + 1 < argc) {
            stokes_tau = std::atof(argv[++k]);
            if (!(stokes_tau > 0.5 && stokes_tau <= 3.0)) {
                std::fprintf(stderr, "--tau T: T in (0.5, 3]\n");
                return 2;
            }
        } else if (std::strcmp(argv[k], "--weighting") == 0 && k + 1 < argc) {
            const std::string w = argv[++k];
            if (w != "nt" && w != "linear") {
                std::fprintf(stderr, "--weighting: 'nt' or 'linear', not '%s'\n", w.c_str());
                return 2;
            }
            stokes_w = w == "nt" ? lbm::Weighting::NobleTorczynski : lbm::Weighting::Linear;
        } else if (std::strcmp(argv[k], "--precision") == 0 && k + 1 < argc) {
            const std::string w = argv[++k];
            if (w != "double" && w != "float") {
                std::fprintf(stderr, "--precision: 'double' or 'float', not '%s'\n", w.c_str());
                return 2;
            }
            stokes_p = w == "double" ? lbm::Precision::Double : lbm::Precision::Float;
        } else if (std::strcmp(argv[k], "--collision") == 0 && k + 1 < argc) {
            stokes_col = argv[++k];
            if (stokes_col != "bgk" && stokes_col != "trt" && stokes_col != "both") {
                std::fprintf(stderr, "--collision: 'bgk', 'trt' or 'both', not '%s'\n", stokes_col.c_str());
                return 2;
            }
        } else if (argv[k][0] == '-') {
            std::fprintf(stderr, "lbm_validate: unknown option '%s'\n", argv[k]);
            return 2;
        } else
            outdir = argv[k];
    }
    static std::string dir;
    dir = outdir;
    std::printf("lbm_validate: %s mode, writing %s/*.json\n", full ? "full" : "quick", outdir.c_str());
    int failed = 0;

    auto record = [](const lbm::validation::CaseResult& c) {
        std::printf("%s  (%.1f s)\n", c.line().c_str(), c.wall_s);
        std::fflush(stdout);
        std::ofstream(dir + "/" + c.name + ".json") << c.json();
    };
    if (stokes_d > 0) {  // --stokes CHI D: the array of L = round(D / CHI)
        spec.L = static_cast<int>(std::lround(stokes_d / stokes_chi));
        spec.D = stokes_d;
        array_mode = true;
    }
    if (array_mode) {
        spec.tau = stokes_tau;
        spec.weighting = stokes_w;
        spec.precision = stokes_p;
        for (auto col : {lbm::Collision::BGK, lbm::Collision::TRT}) {
            if (stokes_col != "both" && stokes_col != (col == lbm::Collision::BGK ? "bgk" : "trt")) continue;
            spec.collision = col;
            const auto r = lbm::validation::stokes_array(spec);
            record(r);
            if (!r.passed()) ++failed;
        }
        return failed ? 1 : 0;
    }
    if (low_resolution) {
        for (const auto& r : lbm::validation::low_resolution_drag(full, record))
            if (!r.passed()) ++failed;
        std::printf("%d case(s) failed\n", failed);
        return failed ? 1 : 0;
    }
    for (const auto& r : lbm::validation::all_cases(full, record))
        if (!r.passed()) ++failed;
    for (const auto& r : lbm::validation::sphere_cases(full, record))
        if (!r.passed()) ++failed;
    std::printf("%d case(s) failed\n", failed);
    return failed ? 1 : 0;
}
