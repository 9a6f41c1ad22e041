// EEff: position/force end-effector attractor, tau = P J^T F (Sec. II.D, Eq. 16);
// wbmc/attractors/end_effector.py.
#pragma once

#include "attractor.hpp"

namespace wbmc {

struct EndEffector : Attractor {
  enum Mode { kPosition = 0, kForce = 1 };
  int site = 0;
  int mode = kPosition;
  double k_spring = 200.0, k_damper = 20.0, max_force = 40.0;  // [N/m], [N s/m], [N]
  Vector3d target = Vector3d::Zero(), target_velocity = Vector3d::Zero();
  Vector3d force_ref = Vector3d::Zero();
  VectorXd f;

  // params: [site, mode, k_spring, k_damper, max_force, target (3), target_velocity (3), force (3)]
  void set(const VectorXd & p) override {
    expect_size(p, 14, "ee");
    site = (int)p(0);
    mode = (int)p(1);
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
