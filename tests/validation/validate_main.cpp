// Runs the validation cases and writes one JSON file per case.
// Usage: lbm_validate [--quick] [--stokes CHI D] [OUTDIR]
//   (default: full mode, all cases, OUTDIR = out/validation); --stokes runs only the periodic
//   array drag at solid fraction CHI = D/L and D cells per diameter, for BGK and TRT.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "cases.hpp"

int main(int argc, char** argv) {
    bool full = true;
    std::string outdir = "out/validation";
    double stokes_chi = 0;
    int stokes_d = 0;
    for (int k = 1; k < argc; ++k) {
        if (std::strcmp(argv[k], "--quick") == 0)
            full = false;
        else if (std::strcmp(argv[k], "--stokes") == 0 && k + 2 < argc) {
            stokes_chi = std::atof(argv[++k]);
            stokes_d = std::atoi(argv[++k]);
            if (!(stokes_chi >= 0.2 && stokes_chi <= 0.7) || stokes_d < 4) {
                std::fprintf(stderr, "--stokes CHI D: CHI in [0.2, 0.7], D >= 4 cells\n");
                return 2;
            }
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
    if (stokes_d > 0) {
        for (auto col : {lbm::Collision::BGK, lbm::Collision::TRT}) {
            const auto r = lbm::validation::stokes_array(stokes_chi, stokes_d, col);
            record(r);
            if (!r.passed()) ++failed;
        }
        return failed ? 1 : 0;
    }
    for (const auto& r : lbm::validation::all_cases(full, record))
        if (!r.passed()) ++failed;
    for (const auto& r : lbm::validation::sphere_cases(full, record))
        if (!r.passed()) ++failed;
    std::printf("%d case(s) failed\n", failed);
    return failed ? 1 : 0;
}
