// The robot effort E = tau_GC^T W tau_GC (Eq. 4) and its exact gradient (Eq. 5).
// C++ twin of wbmc/effort.py: the adjoint of the contact KKT system.
#pragma once

#include <pinocchio/algorithm/frames-derivatives.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>

#include "robot_state.hpp"

namespace wbmc {

inline double effort(const RobotState & s, const VectorXd & w) {
  return w.size() ? s.tau_gc.dot(w.cwiseProduct(s.tau_gc)) : s.tau_gc.squaredNorm();
}

struct EffortGradient {
  MatrixXd dh_dq, dvel, static_dq;  // nv x nv, 6k x nv, nv x nv
  std::vector<pinocchio::Force> fext;  // per joint, for the static-torque derivative
  Matrix6x v_dq, v_dv;
  VectorXd mu, lam, y_mu, y_lam, rhs, zero_a;

  // d(Jc(q) b)/dq (6k x nv): derivative of the stacked LOCAL sole velocities for velocity b.
  void contact_velocity_derivative(RobotState & s, const VectorXd & b) {
    zero_a.setZero(s.nv);
    pinocchio::computeForwardKinematicsDerivatives(*s.model, *s.data, s.q, b, zero_a);
    dvel.resize(s.jc.rows(), s.nv);
    v_dq.setZero(6, s.nv);
    v_dv.setZero(6, s.nv);
    for (size_t i = 0; i < s.contacts.size(); ++i) {
      v_dq.setZero();
      v_dv.setZero();
      pinocchio::getFrameVelocityDerivatives(*s.model, *s.data, s.site_frames[s.contacts[i]],
                                             pinocchio::LOCAL, v_dq, v_dv);
      const int k = s.rows(s.contacts[i]);
      dvel.middleRows(s.contact_row[i], k) = v_dq.topRows(k);
    }
  }

  // grad E (nv, tangent space), every direction including the base; w empty = identity.
  void compute(RobotState & s, const VectorXd & w, VectorXd & grad) {
    const Eigen::Index n = s.n;
    if (s.solver.in_flight()) {  // tau = S h, E = |h_j|_W^2
      dh_dq.setZero(s.nv, s.nv);
      pinocchio::computeGeneralizedGravityDerivatives(*s.model, *s.data, s.q, dh_dq);
      VectorXd wh = s.h.tail(n);
      if (w.size()) wh = w.cwiseProduct(wh);
      grad.noalias() = 2.0 * dh_dq.bottomRows(n).transpose() * wh;
      return;
    }
    s.solver.solve(s.h, mu, lam);
    rhs.setZero(s.nv);
    rhs.tail(n) = 2.0 * mu.tail(n);
    if (w.size()) rhs.tail(n) = rhs.tail(n).cwiseProduct(w);
    s.solver.solve(rhs, y_mu, y_lam);
    // The first two terms in one pass: dh/dq^T y_mu - lambda . (dJc/dq) y_mu is
    // [d(g - Jc^T lambda)/dq]^T y_mu, the static torque's derivative with lambda applied at the
    // soles (each sole's LOCAL wrench moved to its parent joint's frame). The Python tick
    // (wbmc/effort.py) computes the two terms apart; tests/test_compiled.py checks they agree.
    fext.assign(s.model->njoints, pinocchio::Force::Zero());
    for (size_t i = 0; i < s.contacts.size(); ++i) {
      const pinocchio::Frame & frame = s.model->frames[s.site_frames[s.contacts[i]]];
      const Eigen::Index r = s.contact_row[i];  // a point foot takes a force, no moment
      const Vector3d moment =
          s.rows(s.contacts[i]) == 6 ? Vector3d(lam.segment<3>(r + 3)) : Vector3d::Zero();
      const pinocchio::Force wrench(lam.segment<3>(r), moment);
      fext[frame.parentJoint] += frame.placement.act(wrench);
    }
    static_dq.setZero(s.nv, s.nv);
    pinocchio::computeStaticTorqueDerivatives(*s.model, *s.data, s.q, fext, static_dq);
    grad.noalias() = static_dq.transpose() * y_mu;
    contact_velocity_derivative(s, mu);
    grad.noalias() -= dvel.transpose() * y_lam;
  }
};

}  // namespace wbmc
