#include "solver/param_map.hpp"

#include <algorithm>
#include <initializer_list>
#include <stdexcept>

namespace dotcal::solver {
namespace {
// fx and fy moved as one (--fix aspect).
const char *const kTiedFocalName = "f";
} // namespace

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
    std::vector<std::string> group_names;
    for (size_t j = 0; j < groups.size(); j++)
        group_names.push_back(fix.aspect && j == 0 ? kTiedFocalName : intrinsic_name(groups[j][0]));
    set(groups, group_names);
}

ParamMap::ParamMap(const std::vector<std::string> &free_names)
{
    std::vector<std::vector<int>> groups;
    for (const auto &name : free_names) {
        std::vector<int> group;
        if (name == kTiedFocalName)
            group = {FX, FY};
        for (int i = 0; i < kIntrinsicCount && group.empty(); i++)
            if (name == intrinsic_name(i))
                group = {i};
        if (group.empty())
            throw std::invalid_argument("unknown free parameter '" + name + "'");
        for (const auto &g : groups)
            for (int i : group)
                if (std::find(g.begin(), g.end(), i) != g.end())
                    throw std::invalid_argument("free parameter '" + name + "' moves an intrinsic twice");
        groups.push_back(group);
    }
    set(groups, free_names);
}

void ParamMap::set(const std::vector<std::vector<int>> &groups, const std::vector<std::string> &group_names)
{
    p.setZero(kIntrinsicCount, Eigen::Index(groups.size()));
    for (size_t j = 0; j < groups.size(); j++)
        for (int i : groups[j])
            p(i, Eigen::Index(j)) = 1.0;
    names = group_names;
}

} // namespace dotcal::solver
