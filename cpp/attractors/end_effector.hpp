// EEff: position/force end-effector attractor, tau = P J^T F (Sec. II.D, Eq. 16);
// wbmc/attractors/end_effector.py.
#pragma once

#include "attractor.hpp"

namespace wbmc {

struct EndEffector : Attractor {
  enum Mode { kPosition = 0, kForce = 1 };
  int site = -1;
  int mode = -1;
  double k_spring = kUnset, k_damper = kUnset, max_force = kUnset;  // [N/m], [N s/m], [N]
  Vector3d target = Vector3d::Constant(kUnset), target_velocity = Vector3d::Constant(kUnset);
  Vector3d force_ref = Vector3d::Constant(kUnset);
  VectorXd f;

  // params: [site, mode, k_spring, k_damper, max_force, target (3), target_velocity (3), force (3)]
  void set(const VectorXd & p, const RobotState & s) override {
    expect_size(p, 14, "ee");
    site = site_of(p(0), s, "ee");
    mode = choice_of(p(1), 2, "ee", "mode");
    k_spring = p(2);
    k_damper = p(3);
    max_force = p(4);
    target = p.segment<3>(5);
    target_velocity = p.segment<3>(8);
    force_ref = p.segment<3>(11);
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    const Matrix6x & jac = s.frame_jacobian(site);
    Vector3d force;
    if (mode == kForce) {
      force = force_ref;
    } else {
      const Vector3d x = s.frame_placement(site).translation();
      const Vector3d xd = jac.topRows<3>() * s.v;
      force = k_spring * (target - x) + k_damper * (target_velocity - xd);
    }
    const double norm = force.norm();
    if (max_force > 0 && norm > max_force) force *= max_force / norm;
    f.noalias() = jac.topRows<3>().transpose() * force;
    s.project(f, tau);
  }
};

}  // namespace wbmc
