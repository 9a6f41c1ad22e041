// MinEff: attraction to the minimum-effort configuration (Eqs. 4-6); wbmc/attractors/min_effort.py.
#pragma once

#include "../effort.hpp"
#include "attractor.hpp"

namespace wbmc {

struct MinEffort : Attractor {
  enum Reading { kGradient = 0, kEffortDirection = 1, kSignEffort = 2 };
  double gain = kUnset;
  int reading = -1;
  double tau_max = kUnset;  // [N m], 0 = unbounded
  VectorXd w;               // W's diagonal (n), empty = identity
  EffortGradient gradient;
  VectorXd grad, f;

  // params: [gain, reading, tau_max, has_w, w (n if has_w)]
  void set(const VectorXd & p, const RobotState & s) override {
    if (p.size() < 4) expect_size(p, 4, "min_eff");
    const bool has_w = choice_of(p(3), 2, "min_eff", "has_w") == 1;
    expect_size(p, has_w ? 4 + s.n : 4, "min_eff");
    gain = p(0);
    reading = choice_of(p(1), 3, "min_eff", "reading");
    tau_max = p(2);
    if (has_w) w = p.tail(s.n);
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
