// Common types of the compiled tick (cpp/), pinocchio's own style: double, column-major Eigen,
// every per-tick buffer allocated once.
#pragma once

#include <Eigen/Core>
#include <Eigen/Dense>
#include <pinocchio/multibody.hpp>

namespace wbmc {

using Model = pinocchio::Model;
using Data = pinocchio::Data;
using VectorXd = Eigen::VectorXd;
using MatrixXd = Eigen::MatrixXd;
using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Vector3d = Eigen::Vector3d;
using Matrix3d = Eigen::Matrix3d;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Rank tolerance relative to the largest singular value (wbmc.gravity.RANK_RTOL).
constexpr double kRankRtol = 1e-10;

}  // namespace wbmc
