// The WBMC tick (Eq. 1): gravity compensation plus the weighted attractor torques, clipped to
// the actuator limits. C++ twin of wbmc/controller.py (compute_torques); the joint hold, the
// WBMC start and the choice of attractors stay in Python, which calls run() once per tick.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "attractors/centroidal_momentum.hpp"
#include "attractors/end_effector.hpp"
#include "attractors/foot_landing.hpp"
#include "attractors/joint_limits.hpp"
#include "attractors/joint_momentum.hpp"
#include "attractors/min_effort.hpp"
#include "robot_state.hpp"

namespace wbmc {

inline std::unique_ptr<Attractor> make_attractor(const std::string & kind) {
  if (kind == "min_eff") return std::make_unique<MinEffort>();
  if (kind == "mom_j") return std::make_unique<JointMomentum>();
  if (kind == "lin_mom_com") return std::make_unique<CentroidalMomentum>(0);
  if (kind == "ang_mom_com") return std::make_unique<CentroidalMomentum>(3);
  if (kind == "jlim") return std::make_unique<JointLimits>();
  if (kind == "foot_land") return std::make_unique<FootLanding>();
  if (kind == "ee") return std::make_unique<EndEffector>();
  throw std::invalid_argument("no compiled attractor of kind '" + kind + "'");
}

inline std::vector<std::string> compiled_kinds() {
  return {"min_eff", "mom_j", "lin_mom_com", "ang_mom_com", "jlim", "foot_land", "ee"};
}

struct Controller {
  Model model;
  Data data;
  RobotState state;
  VectorXd tau_limit;  // [N m] per joint
  std::vector<std::unique_ptr<Attractor>> attractors;
  VectorXd total, tau_k;  // per-tick buffers

  Controller(Model m, std::vector<pinocchio::FrameIndex> site_frames, VectorXd limit)
  : model(std::move(m)), data(model), tau_limit(std::move(limit)) {
    state.init(model, data, std::move(site_frames));
    if (tau_limit.size() != state.n)
      throw std::invalid_argument("tau_limit: expected " + std::to_string(state.n) + " values");
  }

  int add(const std::string & kind) {
    attractors.push_back(make_attractor(kind));
    return (int)attractors.size() - 1;
  }

  void set(int slot, bool enabled, double weight, const VectorXd & params) {
    if (slot < 0 || slot >= (int)attractors.size())
      throw std::out_of_range("attractor slot " + std::to_string(slot) + " does not exist");
    Attractor & a = *attractors[slot];
    a.set(params);
    a.enabled = enabled;
    a.weight = weight;
  }

  void reset() {
    for (auto & a : attractors) a->reset();
  }

  // One tick. out rows: 0 tau_gc, 1 tau_total, 2 tau_cmd, 3 + k the weighted torque of slot k.
  // Returns whether tau_total is finite.
  template <typename Out>
  bool run(const Eigen::Ref<const VectorXd> & q, const Eigen::Ref<const VectorXd> & v,
           unsigned long long contacts, unsigned long long touching, const bool * locked,
           bool active, Out & out, bool * saturated) {
    state.compute(q, v, contacts, touching, locked);
    out.row(0) = state.tau_gc.transpose();
    total = state.tau_gc;
    tau_k.resize(state.n);
    for (size_t k = 0; k < attractors.size(); ++k) {
      Attractor & a = *attractors[k];
      if (active && a.enabled && a.weight != 0.0) {
        tau_k.setZero();
        a.torque(state, tau_k);
        tau_k *= a.weight;
        total += tau_k;
        out.row(3 + k) = tau_k.transpose();
      } else {
        out.row(3 + k).setZero();
      }
    }
    out.row(1) = total.transpose();
    for (Eigen::Index i = 0; i < state.n; ++i) {
      const double lim = tau_limit(i);
      saturated[i] = std::abs(total(i)) > lim;
      out(2, i) = std::min(std::max(total(i), -lim), lim);
    }
    return total.allFinite();
  }
};

}  // namespace wbmc
