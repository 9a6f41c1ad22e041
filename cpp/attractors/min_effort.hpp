// MinEff: attraction to the minimum-effort configuration (Eqs. 4-6); wbmc/attractors/min_effort.py.
#pragma once

#include "../effort.hpp"
#include "attractor.hpp"

namespace wbmc {

struct MinEffort : Attractor {
  enum Reading { kGradient = 0, kEffortDirection = 1, kSignEffort = 2 };
  double gain = 0.1;
  int reading = kGradient;
  double tau_max = 10.0;  // [N m], 0 = unbounded
  VectorXd w;             // W's diagonal (n), empty = identity
  EffortGradient gradient;
  VectorXd grad, f;

  // params: [gain, reading, tau_max, has_w, w (n if has_w)]
  void set(const VectorXd & p) override {
    if (p.size() < 4) expect_size(p, 4, "min_eff");
    gain = p(0);
    reading = (int)p(1);
    tau_max = p(2);
    if (p(3) != 0.0) w = p.tail(p.size() - 4);
    else w.resize(0);
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override {
    gradient.compute(s, w, grad);
    if (reading == kGradient) {
      f = -gain * grad;
    } else if (reading == kEffortDirection) {
      const double norm = grad.norm();
      const double e = effort(s, w);
      if (norm == 0.0) f.setZero(s.nv);
      else f = (-gain * e / norm) * grad;
    } else {
      const double e = effort(s, w);
      // components that are rounding noise (|g| <= 1e-9 max |g|) get sign 0 (min_effort.py)
      const double dead = grad.size() ? 1e-9 * grad.cwiseAbs().maxCoeff() : 0.0;
      f = grad.unaryExpr([dead](double x) { return double((x > dead) - (x < -dead)); }) *
          (-gain * e);
    }
    s.project(f, tau);
    const double peak = tau.size() ? tau.cwiseAbs().maxCoeff() : 0.0;
    if (tau_max > 0 && peak > tau_max) tau *= tau_max / peak;
  }
};

}  // namespace wbmc
