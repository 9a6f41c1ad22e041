// LMomCOM and AMomCOM (Eqs. 9-12): one struct, the rows of A_g it attracts (0-2 linear, 3-5
// angular); wbmc/attractors/centroidal_momentum.py.
#pragma once

#include <cmath>

#include "attractor.hpp"

namespace wbmc {

struct CentroidalMomentum : Attractor {
  enum Form { kSmoothNorm = 0, kSquared = 1 };
  const int first_row;  // 0: linear (LMomCOM), 3: angular (AMomCOM); the kind, not a parameter
  double gain = kUnset;
  int form = -1;
  double eps = kUnset;
  Vector3d reference = Vector3d::Constant(kUnset);  // h_ref: m v_ref [kg m/s] or l_ref [kg m^2/s]
  double com_gain_m = 0.0;  // LMomCOM: m k_c [kg/s], its CoM servo (0: none)
  Vector3d com_ref = Vector3d::Zero();  // LMomCOM: c_ref [m] (its z unused)
  VectorXd f;

  explicit CentroidalMomentum(int row) : first_row(row) {}

  // [gain, form, eps, h_ref (3)], LMomCOM's then [m k_c, c_ref (3)]
  void set(const VectorXd & p, const RobotState &) override {
    const char * kind = first_row == 0 ? "lin_mom_com" : "ang_mom_com";
    expect_size(p, first_row == 0 ? 10 : 6, kind);
    gain = p(0);
    form = choice_of(p(1), 2, kind, "form");
    eps = p(2);
    reference = p.segment<3>(3);
    if (first_row == 0) {
      com_gain_m = p(6);
      com_ref = p.segment<3>(7);
    }
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    Vector3d ref = reference;
    if (first_row == 0 && com_gain_m > 0) {  // h_ref = m v_ref - m k_c S (c - c_ref)
      Vector3d off = s.com_world - com_ref;
      off.z() = 0.0;
      ref -= com_gain_m * off;
    }
    const Vector3d error = s.hg.segment<3>(first_row) - ref;
    f.noalias() = -gain * (s.ag.middleRows<3>(first_row).transpose() * error);
    if (form == kSmoothNorm) f /= std::sqrt(error.squaredNorm() + eps * eps);
    s.project(f, tau);
  }
};

}  // namespace wbmc
