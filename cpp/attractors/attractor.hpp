// The attractor interface (C++ twin of wbmc/attractors/base.py): tau_k = P f_k, weighted in
// Eq. 1. Parameters arrive packed as one float vector, in the order the Python class's
// `compiled_params()` writes them, only when they change (set()).
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "../robot_state.hpp"

namespace wbmc {

struct Attractor {
  bool enabled = true;
  double weight = 1.0;
  virtual ~Attractor() = default;
  // Unpacks the parameters; throws std::invalid_argument naming the problem.
  virtual void set(const VectorXd & params) = 0;
  // The attractor's joint torque (n) for this tick, unweighted.
  virtual void torque(RobotState & s, Eigen::Ref<VectorXd> tau) = 0;
  // Forget the memory between ticks (FootLanding's touchdown poses).
  virtual void reset() {}
};

inline void expect_size(const VectorXd & p, Eigen::Index size, const char * kind) {
  if (p.size() != size)
    throw std::invalid_argument(std::string(kind) + ": expected " + std::to_string(size) +
                                " packed parameters, got " + std::to_string(p.size()));
}

}  // namespace wbmc
