// Upright: the trunk turned back toward vertical past a free tilt, M = k_rot r - k_rot_damper
// w_tilt, tau = P J_w^T M (Eq. 16's form on a trunk site); wbmc/attractors/upright.py.
#pragma once

#include <cmath>

#include "attractor.hpp"

namespace wbmc {

struct Upright : Attractor {
  int site = -1;
  double k_rot = kUnset, k_rot_damper = kUnset;  // [N m/rad], [N m s/rad]
  double free_tilt = kUnset;                      // [rad]
  VectorXd f;

  // params: [site (-1: none named, no torque), k_rot, k_rot_damper, free_tilt]
  void set(const VectorXd & p, const RobotState & s) override {
    expect_size(p, 4, "upright");
    site = p(0) == -1.0 ? -1 : site_of(p(0), s, "upright");
    k_rot = p(1);
    k_rot_damper = p(2);
    free_tilt = p(3);
  }

  // The rotation vector of the shortest rotation taking the unit axis z to the vertical, less
  // free of its angle (upright.tilt_vector): max(0, theta - free) a / |a|, a = z x e_z.
  static Vector3d tilt_vector(const Vector3d & z, double free) {
    const Vector3d a(z.y(), -z.x(), 0.0);
    const double s = std::hypot(a.x(), a.y());
    if (s <= 1e-12) return Vector3d::Zero();
    const double excess = std::atan2(s, z.z()) - free;
    return excess > 0.0 ? Vector3d((excess / s) * a) : Vector3d::Zero();
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    if (site < 0) {  // no trunk named: nothing (Upright.generalized_force)
      tau.setZero();
      return;
    }
    const auto jac_w = s.frame_jacobian(site).bottomRows<3>();  // world axes
    const Vector3d w = jac_w * s.v;
    const Vector3d w_tilt(w.x(), w.y(), 0.0);
    const Vector3d tilt = tilt_vector(s.frame_placement(site).rotation().col(2), free_tilt);
    const Vector3d moment = k_rot * tilt - k_rot_damper * w_tilt;
    f.noalias() = jac_w.transpose() * moment;
    s.project(f, tau);
  }
};

}  // namespace wbmc
