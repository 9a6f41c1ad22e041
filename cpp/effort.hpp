// The robot effort E = tau_GC^T W tau_GC (Eq. 4) and its exact gradient (Eq. 5).
// C++ twin of wbmc/effort.py: the adjoint of the contact KKT system, its derivatives in two
// passes over the tree (no nv x nv derivative matrix).
#pragma once

#include <vector>

#include "robot_state.hpp"

namespace wbmc {

inline double effort(const RobotState & s, const VectorXd & w) {
  return w.size() ? s.tau_gc.dot(w.cwiseProduct(s.tau_gc)) : s.tau_gc.squaredNorm();
}

// grad E = d/dq [ y_mu . g(q) - lambda . Jc(q) y_mu - y_lambda . Jc(q) mu ] with y_mu, lambda,
// y_lambda, mu held (wbmc/effort.py's three terms): the gradient of one scalar, so one forward
// pass (each body's twist for the velocities y_mu and mu) and one backward pass (what each
// subtree carries) give it, every term in world axes (the CRBA of RobotState::compute left
// oMi and the world Jacobian columns in Data).
//
// Moving joint coordinate k by d moves its subtree rigidly by the twist d s_k (s_k: column k of
// the world Jacobian; the joints here are revolute or the free-flying root, whose tangent is
// local: every joint's own velocity turns with it). With V_p the twist of k's parent body:
// - a sole's LOCAL twist V_i (i below k) changes by -Ad_i^-1 (s_k x V_p): contracted with a
//   LOCAL wrench a, -s_k . (V_p x* F) with F = Ad_i^-* a in world axes; summed over the
//   subtree, F is the subtree's sum of world wrenches (zero for the root: V_p = 0).
// - a body's CoM velocity c'_b changes by w_k x (c'_b - V_p(c_b)) + w_p x s_k(c_b) (the
//   subtree's velocity field turned, the CoM carried through the parent's field), and
//   y . g(q) = -sum_b m_b gravity . c'_b: summed over the subtree with its mass, mass-weighted
//   CoM and momentum.
// tests/test_compiled_effort_gradient.py checks the result against the Python one
// (wbmc/effort.py: pinocchio's derivative algorithms) and against finite differences of E.
struct EffortGradient {
  using Motion = pinocchio::Motion;
  using Force = pinocchio::Force;
  VectorXd mu, lam, y_mu, y_lam, rhs, y_flight;
  std::vector<Motion> v_y, v_mu;         // per joint: its body's world twist for y_mu, mu
  std::vector<Force> f_lam, f_ylam;      // per joint: the subtree's contact wrenches (world)
  std::vector<Vector3d> sub_mc, sub_p;   // per joint: the subtree's sum m c and momentum
  std::vector<double> sub_m;             // per joint: the subtree's mass

  // grad (nv) of y . g(q) - lam . Jc y - ylam . Jc vmu (lam, ylam empty: the gravity term).
  void tree_gradient(const RobotState & s, const VectorXd & y, const VectorXd * vmu,
                     const VectorXd * lam_c, const VectorXd * ylam_c, VectorXd & grad) {
    const Model & m = *s.model;
    const Data & d = *s.data;
    const int nj = m.njoints;
    v_y.resize(nj);
    v_mu.resize(nj);
    f_lam.resize(nj);
    f_ylam.resize(nj);
    sub_mc.resize(nj);
    sub_p.resize(nj);
    sub_m.resize(nj);
    v_y[0].setZero();
    v_mu[0].setZero();
    for (int j = 1; j < nj; ++j) {
      const Eigen::Index idx = m.idx_vs[j], nvj = m.nvs[j];
      const int parent = m.parents[j];
      const auto cols = d.J.middleCols(idx, nvj);
      v_y[j] = v_y[parent] + Motion(cols * y.segment(idx, nvj));
      if (vmu != nullptr) v_mu[j] = v_mu[parent] + Motion(cols * vmu->segment(idx, nvj));
      const pinocchio::Inertia & body = m.inertias[j];
      const Vector3d com = d.oMi[j].act(body.lever());
      sub_m[j] = body.mass();
      sub_mc[j] = body.mass() * com;
      sub_p[j] = body.mass() * (v_y[j].linear() + v_y[j].angular().cross(com));
      f_lam[j].setZero();
      f_ylam[j].setZero();
    }
    if (lam_c != nullptr) {
      for (size_t i = 0; i < s.contacts.size(); ++i) {
        const pinocchio::FrameIndex fid = s.site_frames[s.contacts[i]];
        const int joint = (int)m.frames[fid].parentJoint;
        const Eigen::Index r = s.contact_row[i];
        const bool sole = s.rows(s.contacts[i]) == 6;  // a point foot takes a force, no moment
        const auto wrench = [&](const VectorXd & a) {
          return Force(Vector3d(a.segment<3>(r)), sole ? Vector3d(a.segment<3>(r + 3)) : Vector3d::Zero());
        };
        f_lam[joint] += d.oMf[fid].act(wrench(*lam_c));
        f_ylam[joint] += d.oMf[fid].act(wrench(*ylam_c));
      }
    }
    const Vector3d gravity = m.gravity.linear();
    grad.resize(s.nv);
    for (int j = nj - 1; j > 0; --j) {
      const Eigen::Index idx = m.idx_vs[j], nvj = m.nvs[j];
      const int parent = m.parents[j];
      const Motion & vp = v_y[parent];
      // the subtree's momentum less what the parent's field gives it (w_k x this)
      const Vector3d relative_p = sub_p[j] - sub_m[j] * vp.linear() - vp.angular().cross(sub_mc[j]);
      const Force through_y = vp.cross(f_lam[j]), through_mu = v_mu[parent].cross(f_ylam[j]);
      for (Eigen::Index k = idx; k < idx + nvj; ++k) {
        const Motion sk(d.J.col(k));
        const Vector3d dp = sk.angular().cross(relative_p) +
                            vp.angular().cross(sub_m[j] * sk.linear() + sk.angular().cross(sub_mc[j]));
        double gk = -gravity.dot(dp);
        if (lam_c != nullptr) gk += sk.dot(through_y) + sk.dot(through_mu);
        grad(k) = gk;
      }
      if (parent > 0) {
        sub_m[parent] += sub_m[j];
        sub_mc[parent] += sub_mc[j];
        sub_p[parent] += sub_p[j];
        f_lam[parent] += f_lam[j];
        f_ylam[parent] += f_ylam[j];
      }
    }
  }

  // grad E (nv, tangent space), every direction including the base; w empty = identity.
  void compute(RobotState & s, const VectorXd & w, VectorXd & grad) {
    const Eigen::Index n = s.n;
    if (!s.solver.kkt()) {  // flight (or contacts that do not hold the base, as in Python):
      // tau = S h, E = |h_j|_W^2: grad = d/dq [2 S^T W h_j . g(q)]
      y_flight.setZero(s.nv);
      y_flight.tail(n) = 2.0 * s.h.tail(n);
      if (w.size()) y_flight.tail(n) = y_flight.tail(n).cwiseProduct(w);
      tree_gradient(s, y_flight, nullptr, nullptr, nullptr, grad);
      return;
    }
    s.solver.solve(s.h, mu, lam);
    rhs.setZero(s.nv);
    rhs.tail(n) = 2.0 * mu.tail(n);
    if (w.size()) rhs.tail(n) = rhs.tail(n).cwiseProduct(w);
    s.solver.solve(rhs, y_mu, y_lam);
    tree_gradient(s, y_mu, &mu, &lam, &y_lam, grad);
  }
};

}  // namespace wbmc
