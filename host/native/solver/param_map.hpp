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
    int free_count() const { return int(p.cols()); }
};

const char *intrinsic_name(int index);

} // namespace dotcal::solver
