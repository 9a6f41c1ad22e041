// The WBMC tick (Eq. 1): gravity compensation plus the weighted attractor torques, clipped to
// the actuator limits. C++ twin of wbmc/controller.py (compute_torques); the joint hold, the
// WBMC start and the choice of attractors stay in Python, which calls run() once per tick.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "attractors/centroidal_momentum.hpp"
#include "attractors/contact_share.hpp"
#include "attractors/end_effector.hpp"
#include "attractors/foot_landing.hpp"
#include "attractors/joint_limits.hpp"
#include "attractors/joint_momentum.hpp"
#include "attractors/min_effort.hpp"
#include "attractors/swing_foot.hpp"
#include "attractors/upright.hpp"
#include "robot_state.hpp"

namespace wbmc {

// The compiled attractor kinds: this table is the only place the C++ side names a kind.
// make_attractor() builds from it and compiled_kinds() (Python: _wbmc_tick.kinds(), which
// wbmc.compiled reads to decide what runs here) lists it, so the two cannot disagree.
// tests/test_compiled.py checks the kinds are exactly the Python attractor classes that
// declare a compiled form (override Attractor.compiled_params).
struct CompiledKind {
  const char * kind;  // the Python class's `kind` (wbmc/attractors/)
  std::unique_ptr<Attractor> (*make)();
};

template <typename T, auto... args>
std::unique_ptr<Attractor> make_of() {
  return std::make_unique<T>(args...);
}

inline constexpr CompiledKind kCompiledKinds[] = {
    {"min_eff", &make_of<MinEffort>},
    {"mom_j", &make_of<JointMomentum>},
    {"lin_mom_com", &make_of<CentroidalMomentum, 0>},  // rows 0-2 of A_g (linear)
    {"ang_mom_com", &make_of<CentroidalMomentum, 3>},  // rows 3-5 (angular)
    {"jlim", &make_of<JointLimits>},
    {"foot_land", &make_of<FootLanding>},
    {"ee", &make_of<EndEffector>},
    {"swing_foot", &make_of<SwingFoot>},
    {"upright", &make_of<Upright>},
    {"contact_share", &make_of<ContactShare>},
};

inline std::vector<std::string> compiled_kinds() {
  std::vector<std::string> out;
  for (const CompiledKind & k : kCompiledKinds) out.emplace_back(k.kind);
  return out;
}

inline std::unique_ptr<Attractor> make_attractor(const std::string & kind) {
  for (const CompiledKind & k : kCompiledKinds)
    if (kind == k.kind) return k.make();
  std::string known;
  for (const CompiledKind & k : kCompiledKinds)
    known += (known.empty() ? "" : ", ") + std::string(k.kind);
  throw std::invalid_argument("no compiled attractor of kind '" + kind + "'; compiled: " + known);
}

struct Controller {
  Model model;
  Data data;
  RobotState state;
  VectorXd tau_limit;  // [N m] per joint
  std::vector<std::unique_ptr<Attractor>> attractors;
  std::vector<std::string> kinds;  // per slot, for error messages
  VectorXd total, tau_k, limited;  // per-tick buffers

  Controller(Model m, std::vector<pinocchio::FrameIndex> site_frames, VectorXd limit)
  : model(std::move(m)), data(model), tau_limit(std::move(limit)) {
    state.init(model, data, std::move(site_frames));
    if (tau_limit.size() != state.n)
      throw std::invalid_argument("tau_limit: expected " + std::to_string(state.n) + " values");
  }

  int add(const std::string & kind) {
    attractors.push_back(make_attractor(kind));
    kinds.push_back(kind);
    return (int)attractors.size() - 1;
  }

  void clear() {
    attractors.clear();
    kinds.clear();
  }

  // Every value of the slot's attractor, packed by Python (Attractor.compiled_params).
  void set(int slot, bool enabled, double weight, const VectorXd & params) {
    if (slot < 0 || slot >= (int)attractors.size())
      throw std::out_of_range("attractor slot " + std::to_string(slot) + " does not exist");
    if (!std::isfinite(weight))
      throw std::invalid_argument(kinds[slot] + ".weight: expected a finite number");
    Attractor & a = *attractors[slot];
    a.configured = false;  // a refused vector (set() throws) leaves the slot unable to run
    a.set(params, state);
    a.enabled = enabled;
    a.weight = weight;
    a.configured = true;
  }

  // Every slot has had its parameters (set()): an attractor runs on Python's values only.
  void check_configured() const {
    for (size_t k = 0; k < attractors.size(); ++k)
      if (!attractors[k]->configured)
        throw std::invalid_argument("attractor slot " + std::to_string(k) + " (" + kinds[k] +
                                    ") has no parameters: set() it before run()");
  }

  void reset() {
    for (auto & a : attractors) a->reset();
  }

  // The site the slot's attractor releases from the supports, -1 for none.
  int released_site(int slot) const {
    if (slot < 0 || slot >= (int)attractors.size())
      throw std::out_of_range("attractor slot " + std::to_string(slot) + " does not exist");
    return attractors[slot]->released_site();
  }

  // Every slot's memory between ticks (Attractor::memory), in slot order.
  std::vector<VectorXd> memory() const {
    std::vector<VectorXd> out;
    out.reserve(attractors.size());
    for (const auto & a : attractors) out.push_back(a->memory());
    return out;
  }

  // Restores memory() (one vector per slot); checks every size before changing any slot.
  void set_memory(const std::vector<VectorXd> & mem) {
    if (mem.size() != attractors.size())
      throw std::invalid_argument("memory: expected one vector per slot (" +
                                  std::to_string(attractors.size()) + "), got " +
                                  std::to_string(mem.size()));
    for (size_t k = 0; k < attractors.size(); ++k) {
      const Eigen::Index expected = attractors[k]->memory().size();
      if (mem[k].size() != expected)
        throw std::invalid_argument("memory of slot " + std::to_string(k) + " (" + kinds[k] +
                                    "): expected " + std::to_string(expected) + " values, got " +
                                    std::to_string(mem[k].size()));
    }
    for (size_t k = 0; k < attractors.size(); ++k) attractors[k]->set_memory(mem[k]);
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
    for (size_t k = 0; active && k < attractors.size(); ++k) {  // the limits on the total
      Attractor & a = *attractors[k];
      if (!a.enabled || a.weight == 0.0) continue;
      limited = total;
      if (a.limit_total(state, limited)) {
        out.row(3 + k) += (limited - total).transpose();
        total = limited;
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
