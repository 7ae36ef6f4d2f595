#include "solver/param_map.hpp"

#include <initializer_list>

namespace dotcal::solver {

const char *intrinsic_name(int index)
{
    static const char *const names[kIntrinsicCount] = {"fx", "fy", "cx", "cy", "skew", "k1", "k2",
                                                        "p1", "p2", "k3", "k4", "k5", "k6"};
    return index >= 0 && index < kIntrinsicCount ? names[index] : "?";
}

ParamMap::ParamMap(Model model, const FixOptions &fix)
{
    // One group of intrinsics per free parameter; a fixed aspect moves fx and fy as one, f.
    std::vector<std::vector<int>> groups;
    groups.push_back(fix.aspect ? std::vector<int>{FX, FY} : std::vector<int>{FX});
    const auto each_free = [&groups](bool fixed, std::initializer_list<int> indices) {
        if (!fixed)
            for (int i : indices)
                groups.push_back({i});
    };
    each_free(fix.aspect, {FY});
    each_free(fix.principal, {CX, CY});
    each_free(fix.skew, {SKEW});
    each_free(false, {K1, K2});
    each_free(fix.tangential, {P1, P2});
    each_free(fix.k3, {K3});
    each_free(model != Model::Rational8, {K4, K5, K6});
    p.setZero(kIntrinsicCount, Eigen::Index(groups.size()));
    for (size_t j = 0; j < groups.size(); j++) {
        for (int i : groups[j])
            p(i, Eigen::Index(j)) = 1.0;
        names.push_back(fix.aspect && j == 0 ? "f" : intrinsic_name(groups[j][0]));
    }
}

} // namespace dotcal::solver
