// Common types of the compiled tick (cpp/), pinocchio's own style: double, column-major Eigen,
// every per-tick buffer allocated once.
#pragma once

#include <Eigen/Core>
#include <Eigen/Dense>
#include <pinocchio/multibody.hpp>

namespace wbmc {

template <typename Scalar, int Options>
struct JointCollectionTpl;

// The joints a model from Python can have (module.cpp's build_model refuses any other): a
// pinocchio joint collection of these five instead of pinocchio's default 25, so every
// algorithm's joint visitor is compiled for five types (the build's memory and time).
template <typename ScalarT, int OptionsT>
struct JointCollectionTpl {
  typedef ScalarT Scalar;
  static constexpr int Options = OptionsT;
  typedef pinocchio::JointModelFreeFlyerTpl<Scalar, Options> JointModelFreeFlyer;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 0> JointModelRX;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 1> JointModelRY;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 2> JointModelRZ;
  typedef pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
  typedef pinocchio::JointDataFreeFlyerTpl<Scalar, Options> JointDataFreeFlyer;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 0> JointDataRX;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 1> JointDataRY;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 2> JointDataRZ;
  typedef pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options> JointDataRevoluteUnaligned;
  // (pinocchio's ModelTpl and DataTpl ask the variants for a mimic joint: it is listed, unused)
  typedef pinocchio::JointModelMimicTpl<Scalar, Options, wbmc::JointCollectionTpl> JointModelMimic;
  typedef pinocchio::JointDataMimicTpl<Scalar, Options, wbmc::JointCollectionTpl> JointDataMimic;
  typedef boost::variant<JointModelFreeFlyer, JointModelRX, JointModelRY, JointModelRZ,
                         JointModelRevoluteUnaligned, boost::recursive_wrapper<JointModelMimic>>
      JointModelVariant;
  typedef boost::variant<JointDataFreeFlyer, JointDataRX, JointDataRY, JointDataRZ,
                         JointDataRevoluteUnaligned, boost::recursive_wrapper<JointDataMimic>>
      JointDataVariant;
};

using Model = pinocchio::ModelTpl<double, 0, JointCollectionTpl>;
using Data = pinocchio::DataTpl<double, 0, JointCollectionTpl>;
using VectorXd = Eigen::VectorXd;
using MatrixXd = Eigen::MatrixXd;
using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Vector3d = Eigen::Vector3d;
using Matrix3d = Eigen::Matrix3d;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Rank tolerance relative to the largest singular value (wbmc.gravity.RANK_RTOL).
constexpr double kRankRtol = 1e-10;

}  // namespace wbmc
