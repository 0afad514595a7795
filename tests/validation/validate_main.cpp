// Runs the validation cases and writes one JSON file per case.
// Usage: lbm_validate [--quick] [OUTDIR]   (default: full mode, OUTDIR = out/validation)
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "cases.hpp"

int main(int argc, char** argv) {
    bool full = true;
    std::string outdir = "out/validation";
    for (int k = 1; k < argc; ++k) {
        if (std::strcmp(argv[k], "--quick") == 0)
            full = false;
        else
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
    for (const auto& r : lbm::validation::all_cases(full, record))
        if (!r.passed()) ++failed;
    for (const auto& r : lbm::validation::sphere_cases(full, record))
        if (!r.passed()) ++failed;
    std::printf("%d case(s) failed\n", failed);
    return failed ? 1 : 0;
}
