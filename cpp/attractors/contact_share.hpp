// ContactShare: the point feet's forces under the total torque moved inside their friction
// cones, shared by load (a limit on the total, after Eq. 1's sum); wbmc/attractors/contact_share.py,
// whose module docstring has the equations. Robots on soles are left alone.
#pragma once

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include "attractor.hpp"

namespace wbmc {

struct ContactShare : Attractor {
  static constexpr double kMinLoadFraction = 0.05;  // contact_share.MIN_LOAD_FRACTION
  static constexpr double kRcond = 1e-10;           // the Python reference's lstsq rcond
  double normal_weight = kUnset, cone_fraction = kUnset, load_margin = kUnset;
  int measured = -1;
  std::vector<int> feet;     // the point feet's site indices
  std::vector<double> mu;    // their friction coefficients (MuJoCo's compiled geoms)
  VectorXd tau_limit;        // [N m] the motors' limits (the memory keeps what they get)
  // the memory between ticks (ContactShare.memory): the last tick's feet, time, velocity and
  // the torque applied
  bool has_sites = false, has_v = false, has_tau = false;
  unsigned long long mem_sites = 0;
  double mem_t = -std::numeric_limits<double>::infinity();
  VectorXd mem_v, mem_tau;
  Eigen::Index nv_ = 0;
  // per-tick buffers (sized on the first tick of a contact set, then reused)
  std::vector<int> sites;
  std::vector<Eigen::Index> legs;
  MatrixXd jc, m_inv_jt, a_mat, g_map, jj_t, jb_t, aw, gram6, g_legs;
  VectorXd gravity, b, lam, drift, rhs, lam_w, delta, dtau, zero_a, work_3k, v_prev, qdd,
      joint_rhs, tau_change, w_diag, ref, mu_k, wrench, x_base, x_legs, work_joints, work_base,
      work_legs;
  Eigen::LLT<MatrixXd> mass_llt;
  Eigen::PartialPivLU<MatrixXd> a_lu;
  Eigen::JacobiSVD<MatrixXd> svd_joints, svd_base, svd_legs;

  // params: [normal_weight, cone_fraction, load_margin, measured (0/1), k, sites (k), mu (k),
  // tau_limit (n)]
  void set(const VectorXd & p, const RobotState & s) override {
    if (p.size() < 5) expect_size(p, 5, "contact_share");
    const double kd = p(4);
    if (!(kd >= 0) || kd != (double)(Eigen::Index)kd)
      throw std::invalid_argument("contact_share.feet: expected a count, got " +
                                  std::to_string(kd));
    const Eigen::Index k = (Eigen::Index)kd;
    expect_size(p, 5 + 2 * k + s.n, "contact_share");
    const int m = choice_of(p(3), 2, "contact_share", "measured");
    std::vector<int> new_feet;
    for (Eigen::Index i = 0; i < k; ++i) {
      const int site = site_of(p(5 + i), s, "contact_share");
      if (s.rows(site) != 3)
        throw std::invalid_argument("contact_share.site: site " + std::to_string(site) +
                                    " is not a point foot");
      new_feet.push_back(site);
    }
    normal_weight = p(0);
    cone_fraction = p(1);
    load_margin = p(2);
    measured = m;
    feet = new_feet;
    mu.assign(p.data() + 5 + k, p.data() + 5 + 2 * k);
    tau_limit = p.tail(s.n);
    if (nv_ != s.nv) {
      nv_ = s.nv;
      reset();
    }
  }

  void reset() override {
    has_sites = has_v = has_tau = false;
    mem_sites = 0;
    mem_t = -std::numeric_limits<double>::infinity();
    mem_v.setZero(nv_);  // (in place: reset() also runs on every tick not on point feet)
    mem_tau.setZero(tau_limit.size());
  }

  // [has_sites, sites (a bit mask), t [s], has_v, v (nv), has_tau, tau (n)]; what is not
  // known is zero (t: -inf until a tick is known).
  VectorXd memory() const override {
    const Eigen::Index n = tau_limit.size();
    VectorXd m = VectorXd::Zero(5 + nv_ + n);
    m(0) = has_sites;
    m(1) = (double)mem_sites;
    m(2) = mem_t;
    m(3) = has_v;
    if (has_v) m.segment(4, nv_) = mem_v;
    m(4 + nv_) = has_tau;
    if (has_tau) m.tail(n) = mem_tau;
    return m;
  }

  void set_memory(const Eigen::Ref<const VectorXd> & m) override {
    const Eigen::Index n = tau_limit.size();
    if (m.size() != 5 + nv_ + n)
      throw std::invalid_argument("contact_share.memory: expected " + std::to_string(5 + nv_ + n) +
                                  " values ([has_sites, sites, t, has_v, v (nv), has_tau, tau "
                                  "(n)]), got " + std::to_string(m.size()));
    for (const Eigen::Index flag : {Eigen::Index(0), Eigen::Index(3), 4 + nv_})
      if (m(flag) != 0.0 && m(flag) != 1.0)
        throw std::invalid_argument("contact_share.memory: a flag must be 0 or 1, got " +
                                    std::to_string(m(flag)));
    has_sites = m(0) == 1.0;
    mem_sites = (unsigned long long)m(1);
    mem_t = m(2);
    has_v = m(3) == 1.0;
    mem_v = m.segment(4, nv_);
    has_tau = m(4 + nv_) == 1.0;
    mem_tau = m.tail(n);
  }

  void torque(RobotState & s, Eigen::Ref<VectorXd> tau) override { tau.setZero(); }

  // out = the minimum-norm least-squares solution of A x = rhs, singular values at or below
  // kRcond of the largest dropped (numpy's lstsq at that rcond); `svd` keeps its storage.
  static void lstsq(Eigen::JacobiSVD<MatrixXd> & svd, const MatrixXd & a, const VectorXd & rhs,
                    VectorXd & work, VectorXd & out) {
    svd.compute(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const VectorXd & sv = svd.singularValues();
    const double cutoff = kRcond * (sv.size() ? sv(0) : 0.0);
    work.noalias() = svd.matrixU().transpose() * rhs;
    for (Eigen::Index i = 0; i < sv.size(); ++i) work(i) = sv(i) > cutoff ? work(i) / sv(i) : 0.0;
    out.noalias() = svd.matrixV() * work;
  }

  bool limit_total(RobotState & s, Eigen::Ref<VectorXd> total) override {
    bool all_points = s.contacts.size() >= 2;
    for (int c : s.contacts) all_points = all_points && s.rows(c) == 3;
    if (!all_points) {  // (memory.clear())
      reset();
      return false;
    }
    sites.clear();
    unsigned long long site_mask = 0;
    for (int c : s.contacts)
      if (s.touching(c)) {
        sites.push_back(c);
        site_mask |= 1ULL << c;
      }
    if (sites.size() < 2) {
      has_tau = false;
      return false;
    }
    const Model & model = *s.model;
    Data & data = *s.data;
    const Eigen::Index nv = s.nv, n = s.n, k = (Eigen::Index)sites.size();
    // b = C v + h (velocity_terms); data.a the acceleration at qdd = 0, for the feet's drift
    pinocchio::computeGeneralizedGravity(model, data, s.q);
    gravity = data.g;
    pinocchio::nonLinearEffects(model, data, s.q, s.v);
    b = s.h + data.nle - gravity;
    zero_a.setZero(nv);
    pinocchio::forwardKinematics(model, data, s.q, s.v, zero_a);
    jc.resize(3 * k, nv);
    drift.resize(3 * k);
    for (Eigen::Index i = 0; i < k; ++i) {
      jc.middleRows(3 * i, 3) = s.frame_jacobian(sites[i]).topRows<3>();
      drift.segment<3>(3 * i) = pinocchio::getFrameClassicalAcceleration(
                                    model, data, s.site_frames[sites[i]],
                                    pinocchio::LOCAL_WORLD_ALIGNED)
                                    .linear();
    }
    // the rigid contact model (rigid_contact_forces, force_map)
    mass_llt.compute(s.mass_matrix);
    m_inv_jt = mass_llt.solve(jc.transpose());
    a_mat.noalias() = jc * m_inv_jt;
    a_lu.compute(a_mat);
    rhs = b;
    rhs.tail(n) -= total;
    work_3k.noalias() = m_inv_jt.transpose() * rhs;
    work_3k -= drift;
    lam = a_lu.solve(work_3k);
    g_map = a_lu.solve(m_inv_jt.bottomRows(n).transpose());  // (3k x n)
    // measured_forces: the last tick's forces from the legs' joint rows, plus the model's
    // change for this tick's torque
    if (measured) {
      const double dt = s.time - (has_sites ? mem_t : -std::numeric_limits<double>::infinity());
      const bool known = has_sites && mem_sites == site_mask && 0.0 < dt && dt < 0.1 && has_tau;
      const bool had_v = has_v;
      v_prev = mem_v;
      has_sites = true;
      mem_sites = site_mask;
      mem_t = s.time;
      has_v = true;
      mem_v = s.v;
      if (known && had_v) {
        qdd = (s.v - v_prev) / dt;
        joint_rhs.noalias() = s.mass_matrix.bottomRows(n) * qdd;
        joint_rhs += b.tail(n) - mem_tau;
        jj_t = jc.rightCols(n).transpose();
        lstsq(svd_joints, jj_t, joint_rhs, work_joints, lam);
        tau_change = total - mem_tau;
        lam.noalias() -= g_map * tau_change;
      }
    }
    // least_cost_forces: tangential shares by mu N, the normal forces kept
    double n_bar = 0.0;
    for (Eigen::Index i = 0; i < k; ++i) n_bar += lam(3 * i + 2);
    n_bar = std::max(n_bar / (double)k, 1e-6);
    w_diag.resize(3 * k);
    ref.setZero(3 * k);
    mu_k.resize(k);
    for (Eigen::Index i = 0; i < k; ++i) {
      mu_k(i) = foot_mu(sites[i]);
      const double load = std::max(lam(3 * i + 2), kMinLoadFraction * n_bar);
      w_diag(3 * i) = w_diag(3 * i + 1) = 1.0 / (mu_k(i) * load);
      w_diag(3 * i + 2) = normal_weight / n_bar;
      ref(3 * i + 2) = lam(3 * i + 2);
    }
    jb_t = jc.leftCols(6).transpose();  // (6 x 3k)
    aw = jb_t * w_diag.cwiseInverse().asDiagonal();
    gram6.noalias() = aw * jb_t.transpose();
    wrench.noalias() = jb_t * lam;
    wrench.noalias() -= jb_t * ref;
    lstsq(svd_base, gram6, wrench, work_base, x_base);
    lam_w = ref;
    lam_w.noalias() += aw.transpose() * x_base;
    if (cone_fraction > 0) {  // clip_to_cones
      const double margin = load_margin * n_bar;
      for (Eigen::Index i = 0; i < k; ++i) {
        const double t = std::hypot(lam_w(3 * i), lam_w(3 * i + 1));
        const double cap = cone_fraction * mu_k(i) * std::max(lam_w(3 * i + 2) - margin, 0.0);
        if (t > cap) {
          const double scale = cap / std::max(t, 1e-12);
          lam_w(3 * i) *= scale;
          lam_w(3 * i + 1) *= scale;
        }
      }
    }
    delta = lam_w - lam;
    dtau.setZero(n);
    if (cone_fraction > 0) {  // the torque of the change, on the standing legs' joints
      legs.clear();
      for (Eigen::Index j = 0; j < n; ++j)
        if (jc.col(6 + j).cwiseAbs().maxCoeff() > 0.0) legs.push_back(j);
      g_legs.resize(3 * k, (Eigen::Index)legs.size());
      for (size_t j = 0; j < legs.size(); ++j) g_legs.col(j) = g_map.col(legs[j]);
      lstsq(svd_legs, g_legs, delta, work_legs, x_legs);
      for (size_t j = 0; j < legs.size(); ++j) dtau(legs[j]) = -x_legs(j);
    } else {
      dtau.noalias() = -(jc.rightCols(n).transpose() * delta);
    }
    total += weight * dtau;
    mem_tau = total.cwiseMax(-tau_limit).cwiseMin(tau_limit);  // what the motors get
    has_tau = true;
    return true;
  }

 private:
  double foot_mu(int site) const {
    for (size_t i = 0; i < feet.size(); ++i)
      if (feet[i] == site) return mu[i];
    throw std::invalid_argument("contact_share: site " + std::to_string(site) +
                                " is a point support with no friction packed");
  }
};

}  // namespace wbmc
