// MinEff: attraction to the minimum-effort configuration (Eqs. 4-6); wbmc/attractors/min_effort.py.
#pragma once

#include <algorithm>
#include <string>

#include "../effort.hpp"
#include "attractor.hpp"

namespace wbmc {

struct MinEffort : Attractor {
  enum Reading { kGradient = 0, kEffortDirection = 1, kSignEffort = 2 };
  double gain = kUnset;
  int reading = -1;
  double tau_max = kUnset;  // [N m], 0 = unbounded
  VectorXd w;               // W's diagonal (n), empty = identity
  double fade = 0.0;        // [rad] the quiet rest's fade before JLim's thresholds; 0 = none
  VectorXd theta_lo, theta_hi;  // JLim's thresholds [rad], -inf / +inf where it guards none
  EffortGradient gradient;
  VectorXd grad, f;

  // params: [gain, reading, tau_max, has_w, w (n if has_w)], then, only while the push
  // respects JLim's zone, [fade, theta_lo (n), theta_hi (n)] (min_effort.py compiled_params)
  void set(const VectorXd & p, const RobotState & s) override {
    if (p.size() < 4) expect_size(p, 4, "min_eff");
    const bool has_w = choice_of(p(3), 2, "min_eff", "has_w") == 1;
    const Eigen::Index base = has_w ? 4 + s.n : 4, zoned = base + 1 + 2 * s.n;
    if (p.size() != base && p.size() != zoned)
      throw std::invalid_argument("min_eff: expected " + std::to_string(base) +
                                  " packed parameters (or " + std::to_string(zoned) +
                                  " with JLim's zone), got " + std::to_string(p.size()));
    if (p.size() == zoned && !(p(base) > 0))
      throw std::invalid_argument("min_eff.limit_fade: expected > 0 when packed, got " +
                                  std::to_string(p(base)));
    gain = p(0);
    reading = choice_of(p(1), 3, "min_eff", "reading");
    tau_max = p(2);
    if (has_w) w = p.segment(4, s.n);
    else w.resize(0);
    if (p.size() == zoned) {
      fade = p(base);
      theta_lo = p.segment(base + 1, s.n);
      theta_hi = p.segment(base + 1 + s.n, s.n);
    } else {
      fade = 0.0;
      theta_lo.resize(0);
      theta_hi.resize(0);
    }
  }

  // The quiet rest (fade_toward_limits in min_effort.py): each joint torque toward a limit
  // scaled by clip(distance to JLim's threshold on that side / fade, 0, 1), after P.
  void fade_toward_limits(const RobotState & s, Eigen::Ref<VectorXd> tau) const {
    const auto q = s.q.tail(s.n);
    for (Eigen::Index i = 0; i < s.n; ++i) {
      if (tau(i) < 0.0) tau(i) *= std::min(std::max((q(i) - theta_lo(i)) / fade, 0.0), 1.0);
      else if (tau(i) > 0.0) tau(i) *= std::min(std::max((theta_hi(i) - q(i)) / fade, 0.0), 1.0);
    }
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
    if (fade > 0.0) fade_toward_limits(s, tau);
    const double peak = tau.size() ? tau.cwiseAbs().maxCoeff() : 0.0;
    if (tau_max > 0 && peak > tau_max) tau *= tau_max / peak;
  }
};

}  // namespace wbmc
