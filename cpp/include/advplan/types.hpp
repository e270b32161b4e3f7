#pragma once
// Types every area shares, so that none has to include another area's headers for them.

#include <Eigen/Core>

namespace advplan {

/// N × d, one state (or point) per row, rows contiguous: how paths, goal sets and key-point paths
/// are stored and how numpy hands them over (C order).
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace advplan
