// JLim: repulsion from the joint limits (Eqs. 13-15), a joint-space reflex (not projected);
// wbmc/attractors/joint_limits.py.
#pragma once

#include <algorithm>

#include "attractor.hpp"

namespace wbmc {

struct JointLimits : Attractor {
  double k_spring = kUnset;          // [N m]
  double k_damper = kUnset;          // [N m s/rad]
  VectorXd q_lower, q_upper, delta;  // [rad], [rad], Delta per joint

  // params: [k_spring, k_damper, q_lower (n), q_upper (n), delta (n)]
  void set(const VectorXd & p, const RobotState & s) override {
    const Eigen::Index n = s.n;
    expect_size(p, 2 + 3 * n, "jlim");
    k_spring = p(0);
    k_damper = p(1);
    q_lower = p.segment(2, n);
    q_upper = p.segment(2 + n, n);
    delta = p.segment(2 + 2 * n, n);
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    const auto q = s.q.tail(s.n);
    const auto qd = s.v.tail(s.n);
    for (Eigen::Index i = 0; i < s.n; ++i) {
      const double band = delta(i) * (q_upper(i) - q_lower(i));
      tau(i) = 0.0;
      if (!(band > 0)) continue;
      const double theta_lo = q_lower(i) + band, theta_hi = q_upper(i) - band;
      if (q(i) < theta_lo) {
        const double r = (theta_lo - q(i)) / band;
        tau(i) = std::max(k_spring * r * r - k_damper * qd(i), 0.0);
      } else if (q(i) > theta_hi) {
        const double r = (q(i) - theta_hi) / band;
        tau(i) = std::min(-k_spring * r * r - k_damper * qd(i), 0.0);
      }
    }
  }
};

}  // namespace wbmc
