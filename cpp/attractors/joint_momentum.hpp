// MomJ: attraction to zero joint momentum, f = -k_MJ M(q) v (Eq. 8); wbmc/attractors/joint_momentum.py.
#pragma once

#include "attractor.hpp"

namespace wbmc {

struct JointMomentum : Attractor {
  double gain = kUnset;  // [1/s]
  VectorXd f;

  void set(const VectorXd & p, const RobotState &) override {  // [gain]
    expect_size(p, 1, "mom_j");
    gain = p(0);
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    f.noalias() = -gain * (s.mass_matrix * s.v);
    s.project(f, tau);
  }
};

}  // namespace wbmc
