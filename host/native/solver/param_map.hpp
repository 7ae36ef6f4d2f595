// Which of the 13 intrinsics the solver moves: a linear map from the free
// parameters q to the full vector, full = base + P q (aspect ties fy to fx).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/types.hpp"

namespace dotcal::solver {

struct ParamMap {
    Eigen::Matrix<double, kIntrinsicCount, Eigen::Dynamic> p;
    std::vector<std::string> names; // one per free parameter

    ParamMap(Model model, const FixOptions &fix);
    // The map a solve used, from its names (a result's free_parameters): the
    // one place that says what a name moves. Throws std::invalid_argument on
    // an unknown or repeated name.
    explicit ParamMap(const std::vector<std::string> &free_names);
    int free_count() const { return int(p.cols()); }

private:
    void set(const std::vector<std::vector<int>> &groups, const std::vector<std::string> &group_names);
};

const char *intrinsic_name(int index);

} // namespace dotcal::solver
