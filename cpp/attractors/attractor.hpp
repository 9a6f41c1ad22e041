// The attractor interface (C++ twin of wbmc/attractors/base.py): tau_k = P f_k, weighted in
// Eq. 1. Parameters arrive packed as one float vector, in the order the Python class's
// `compiled_params()` writes them, only when they change (set()).
//
// No parameter has a default here: every value comes from Python's packing, so a default
// changed in wbmc/attractors/ cannot drift from a copy in C++. Members start unset (NaN, or -1
// for a choice); an attractor never set() refuses to run (Controller::run), and set() refuses a
// packed vector of the wrong length or a choice out of range.
#pragma once

#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "../robot_state.hpp"

namespace wbmc {

constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();

struct Attractor {
  bool configured = false;  // set() has been called: every parameter below is Python's
  bool enabled = false;
  double weight = kUnset;
  virtual ~Attractor() = default;
  // Unpacks the parameters (checked against the robot: sizes, site indices); throws
  // std::invalid_argument naming the problem.
  virtual void set(const VectorXd & params, const RobotState & s) = 0;
  // The attractor's joint torque (n) for this tick, unweighted.
  virtual void torque(RobotState & s, Eigen::Ref<VectorXd> tau) = 0;
  // Forget the memory between ticks (FootLanding's touchdown poses).
  virtual void reset() {}
  // The memory between ticks as a flat vector (empty: none), and its restore: set_memory(
  // memory()) leaves the next ticks bit for bit the same (the history's rewind).
  virtual VectorXd memory() const { return VectorXd(); }
  virtual void set_memory(const Eigen::Ref<const VectorXd> & m) {
    if (m.size() != 0)
      throw std::invalid_argument("memory: this attractor keeps none, got " +
                                  std::to_string(m.size()) + " values (expected 0)");
  }
  // A support site this attractor releases from the contact set (a swing foot), else -1.
  virtual int released_site() const { return -1; }
  // A limit on the tick's total torque (n), after every attractor's (a swing foot's stance
  // sole, Attractor.limit_total in Python): whether it limited it (the change is booked on
  // this attractor's row).
  virtual bool limit_total(RobotState &, Eigen::Ref<VectorXd>) { return false; }
};

inline void expect_size(const VectorXd & p, Eigen::Index size, const char * kind) {
  if (p.size() != size)
    throw std::invalid_argument(std::string(kind) + ": expected " + std::to_string(size) +
                                " packed parameters, got " + std::to_string(p.size()));
}

// A packed choice (an index into the Python class's tuple of names) in [0, count).
inline int choice_of(double packed, int count, const char * kind, const char * field) {
  if (!(packed >= 0 && packed < count) || packed != (double)(int)packed)
    throw std::invalid_argument(std::string(kind) + "." + field + ": expected an index in [0, " +
                                std::to_string(count - 1) + "], got " + std::to_string(packed));
  return (int)packed;
}

// A packed site index: one of the model's sites.
inline int site_of(double packed, const RobotState & s, const char * kind) {
  const double count = (double)s.site_frames.size();
  if (!(packed >= 0 && packed < count) || packed != (double)(int)packed)
    throw std::invalid_argument(std::string(kind) + ".site: expected a site index in [0, " +
                                std::to_string(s.site_frames.size()) + "), got " +
                                std::to_string(packed));
  return (int)packed;
}

}  // namespace wbmc
