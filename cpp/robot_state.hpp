// One tick's kinematics and dynamics, computed once and shared by every attractor.
// C++ twin of wbmc/state.py (RobotState.compute).
#pragma once

#include <vector>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>

#include "projection.hpp"
#include "types.hpp"

namespace wbmc {

struct RobotState {
  const Model * model = nullptr;
  Data * data = nullptr;
  Eigen::Index n = 0, nv = 0;
  std::vector<pinocchio::FrameIndex> site_frames;  // site index -> pinocchio frame
  std::vector<char> site_point;  // per site: a point foot (a 3D contact), else a sole (6D)

  // per tick (buffers sized once)
  VectorXd q, v;
  MatrixXd mass_matrix;  // M(q), full
  VectorXd h;            // g(q)
  MatrixXd jc;           // stacked LOCAL 6D contact Jacobians (6k x nv)
  std::vector<int> contacts;  // site indices treated as supports
  unsigned long long touching_mask = 0;  // site bits pressing on the floor now
  unsigned long long contact_mask = 0;
  ContactProjection solver;  // Eq. 3 (apply() is P f)
  MatrixXd p_locked;         // P with locked joints kept still (valid when has_locked)
  bool has_locked = false;
  VectorXd tau_gc;           // P h
  Matrix6x ag;               // centroidal momentum matrix
  Eigen::Matrix<double, 6, 1> hg;
  Vector3d com_world;
  double time = 0.0;  // [s] the tick's time (Controller::set_time), for attractors that time

  Matrix6x j6;  // one contact's Jacobian (buffer)
  std::vector<Eigen::Index> contact_row;  // first row of each contact in jc

  // Rows of a contact's constraint: 3 for a point foot (its velocity), 6 for a sole.
  int rows(int site) const {
    return (size_t)site < site_point.size() && site_point[site] ? 3 : 6;
  }

  // frame Jacobians (LOCAL_WORLD_ALIGNED), computed on first use per tick
  std::vector<Matrix6x> frame_jac;
  std::vector<char> frame_jac_ok;

  void init(const Model & m, Data & d, std::vector<pinocchio::FrameIndex> frames) {
    model = &m;
    data = &d;
    nv = m.nv;
    n = m.nv - 6;
    site_frames = std::move(frames);
    site_point.assign(site_frames.size(), 0);
    q.resize(m.nq);
    v.resize(nv);
    mass_matrix.resize(nv, nv);
    h.resize(nv);
    tau_gc.resize(n);
    frame_jac.assign(site_frames.size(), Matrix6x::Zero(6, nv));
    frame_jac_ok.assign(site_frames.size(), 0);
  }

  bool touching(int site) const { return (touching_mask >> site) & 1ULL; }
  bool in_contact(int site) const { return (contact_mask >> site) & 1ULL; }

  // Runs pinocchio once for (q, v) and derives every term (wbmc.state.RobotState.compute).
  // locked: bool per joint (nullptr or all false: none).
  void compute(const Eigen::Ref<const VectorXd> & q_in, const Eigen::Ref<const VectorXd> & v_in,
               unsigned long long contacts_bits, unsigned long long touching_bits,
               const bool * locked) {
    const Model & m = *model;
    Data & d = *data;
    q = q_in;
    v = v_in;
    // One CRBA pass in the world convention gives the kinematics (oMi, joint Jacobians), M
    // (armature included) and, as a by-product, the centroidal map A_g (linear rows, then
    // angular about the CoM, world axes) and the CoM; h_g = A_g v, and
    // g(q) = dV/dq with V = -m gravity . com(q): g = -A_lin^T gravity (= m Jcom^T (-gravity)).
    // The Python tick (wbmc/state.py) gets the same terms from computeAllTerms and
    // computeGeneralizedGravity; tests/test_compiled.py checks they agree.
    pinocchio::crba(m, d, q, pinocchio::Convention::WORLD);
    // (the sites' frames only: the only frames read, by the attractors and the effort gradient)
    for (const pinocchio::FrameIndex f : site_frames) pinocchio::updateFramePlacement(m, d, f);
    mass_matrix = d.M;
    mass_matrix.triangularView<Eigen::StrictlyLower>() =
        mass_matrix.transpose().triangularView<Eigen::StrictlyLower>();
    com_world = d.com[0];
    ag = d.Ag;
    hg.noalias() = ag * v;
    h.noalias() = -(ag.topRows<3>().transpose() * m.gravity.linear());
    contact_mask = contacts_bits;
    touching_mask = touching_bits;
    contacts.clear();
    for (int s = 0; s < (int)site_frames.size(); ++s)
      if ((contacts_bits >> s) & 1ULL) contacts.push_back(s);
    Eigen::Index total = 0;
    for (int c : contacts) total += rows(c);
    jc.resize(total, nv);
    j6.resize(6, nv);
    contact_row.resize(contacts.size());
    Eigen::Index r = 0;
    for (size_t i = 0; i < contacts.size(); ++i) {
      j6.setZero();
      pinocchio::getFrameJacobian(m, d, site_frames[contacts[i]], pinocchio::LOCAL, j6);
      const int k = rows(contacts[i]);
      jc.middleRows(r, k) = j6.topRows(k);  // (a point's velocity: the linear rows)
      contact_row[i] = r;
      r += k;
    }
    solver.compute(jc, n);
    has_locked = false;
    if (locked != nullptr) {
      std::vector<Eigen::Index> free;
      for (Eigen::Index i = 0; i < n; ++i)
        if (!locked[i]) free.push_back(i);
      if ((Eigen::Index)free.size() < n) {
        has_locked = true;
        const Eigen::Index nf = (Eigen::Index)free.size();
        MatrixXd jc_keep(jc.rows(), 6 + nf);
        jc_keep.leftCols(6) = jc.leftCols(6);
        for (Eigen::Index j = 0; j < nf; ++j) jc_keep.col(6 + j) = jc.col(6 + free[j]);
        const MatrixXd p_free = projector_eq3_basis(jc_keep, nf);
        p_locked.setZero(n, nv);
        for (Eigen::Index r = 0; r < nf; ++r) {
          for (Eigen::Index c = 0; c < 6; ++c) p_locked(free[r], c) = p_free(r, c);
          for (Eigen::Index c = 0; c < nf; ++c) p_locked(free[r], 6 + free[c]) = p_free(r, 6 + c);
        }
      }
    }
    solver.apply(h, tau_gc);
    std::fill(frame_jac_ok.begin(), frame_jac_ok.end(), 0);
  }

  // 6 x nv Jacobian of a site, LOCAL_WORLD_ALIGNED (cached for the tick).
  const Matrix6x & frame_jacobian(int site) {
    if (!frame_jac_ok[site]) {
      frame_jac[site].setZero();
      pinocchio::getFrameJacobian(*model, *data, site_frames[site],
                                  pinocchio::LOCAL_WORLD_ALIGNED, frame_jac[site]);
      frame_jac_ok[site] = 1;
    }
    return frame_jac[site];
  }

  const pinocchio::SE3 & frame_placement(int site) const { return data->oMf[site_frames[site]]; }

  // P f (joint torques of a generalized force), through the attractors' projection (with
  // locked joints kept still when some are).
  template <typename Out>
  void project(const Eigen::Ref<const VectorXd> & f, Out && tau) const {
    if (has_locked) tau.noalias() = p_locked * f;
    else solver.apply(f, tau);
  }
};

}  // namespace wbmc
