#include "solver/param_map.hpp"

namespace dotcal::solver {

const char *intrinsic_name(int index)
{
    static const char *const names[kIntrinsicCount] = {"fx", "fy", "cx", "cy", "skew", "k1", "k2",
                                                        "p1", "p2", "k3", "k4", "k5", "k6"};
    return index >= 0 && index < kIntrinsicCount ? names[index] : "?";
}

ParamMap::ParamMap(Model model, const FixOptions &fix)
{
    std::vector<std::vector<int>> groups;
    groups.push_back(fix.aspect ? std::vector<int>{FX, FY} : std::vector<int>{FX});
    if (!fix.aspect)
        groups.push_back({FY});
    if (!fix.principal) {
        groups.push_back({CX});
        groups.push_back({CY});
    }
    if (!fix.skew)
        groups.push_back({SKEW});
    groups.push_back({K1});
    groups.push_back({K2});
    if (!fix.tangential) {
        groups.push_back({P1});
        groups.push_back({P2});
    }
    if (!fix.k3)
        groups.push_back({K3});
    if (model == Model::Rational8) {
        groups.push_back({K4});
        groups.push_back({K5});
        groups.push_back({K6});
    }
    p.setZero(kIntrinsicCount, Eigen::Index(groups.size()));
    for (size_t j = 0; j < groups.size(); j++) {
        for (int i : groups[j])
            p(i, Eigen::Index(j)) = 1.0;
        names.push_back(fix.aspect && j == 0 ? "f" : intrinsic_name(groups[j][0]));
    }
}

} // namespace dotcal::solver
