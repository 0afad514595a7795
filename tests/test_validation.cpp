// Quick versions of the validation cases (full versions: make validate). Each prints its
// measured value next to its reference and tolerance.
#include <gtest/gtest.h>

#include <cstdio>

#include "validation/cases.hpp"

namespace {

using namespace lbm::validation;

void check(const CaseResult& r) {
    std::printf("  %s\n", r.line().c_str());
    for (const auto& [k, v] : r.details) std::printf("      %-28s %.6e\n", k.c_str(), v);
    EXPECT_TRUE(r.passed()) << r.line();
}

TEST(Validation, PoiseuilleBgkSecondOrder) { check(poiseuille_bgk_convergence(false)); }
TEST(Validation, PoiseuilleTrtExact) {
    for (const auto& r : poiseuille_trt_exact(false)) check(r);
}
TEST(Validation, PressureChannelBgk) { check(pressure_channel(false, lbm::Collision::BGK)); }
TEST(Validation, PressureChannelTrt) {
    const auto r = pressure_channel(false, lbm::Collision::TRT);
    check(r);
    for (const auto& [k, v] : r.details) {
        if (k == "inflow_outflow_rel_diff") {
            EXPECT_LE(v, 1e-6);
        }
    }
}
TEST(Validation, TaylorGreenBgkDouble) {
    check(taylor_green(false, lbm::Collision::BGK, lbm::Precision::Double));
}
TEST(Validation, TaylorGreenTrtFloat) {
    check(taylor_green(false, lbm::Collision::TRT, lbm::Precision::Float));
}
TEST(Validation, ClosedBoxMass) { check(closed_box_mass(false)); }

}  // namespace
