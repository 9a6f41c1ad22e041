// Floating-base gravity compensation through the contact null space (paper Eqs. 2-3).
// C++ twin of wbmc/gravity.py: ContactProjection (Eq. 3 from Nc, no basis) and
// projector_eq3_basis (Eq. 3 from an explicit basis, for the locked-joint variant).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <vector>

#include "types.hpp"

namespace wbmc {

// Moore-Penrose pseudo-inverse with singular values below rtol * s_max dropped (numpy's pinv).
inline MatrixXd pinv(const MatrixXd & a, double rtol = kRankRtol) {
  if (a.size() == 0) return MatrixXd::Zero(a.cols(), a.rows());
  Eigen::JacobiSVD<MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const VectorXd & s = svd.singularValues();
  const double cutoff = rtol * (s.size() ? s(0) : 0.0);
  VectorXd s_inv = VectorXd::Zero(s.size());
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s(i) > cutoff) s_inv(i) = 1.0 / s(i);
  return svd.matrixV() * s_inv.asDiagonal() * svd.matrixU().transpose();
}

// Orthonormal basis of null(jc) (nv x r): SVD, rank by rtol.
inline MatrixXd nullspace_basis(const MatrixXd & jc, double rtol = kRankRtol) {
  const Eigen::Index nv = jc.cols();
  if (jc.rows() == 0) return MatrixXd::Identity(nv, nv);
  Eigen::JacobiSVD<MatrixXd> svd(jc, Eigen::ComputeFullV);
  const VectorXd & s = svd.singularValues();
  Eigen::Index rank = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s(i) > rtol * s(0)) ++rank;
  return svd.matrixV().rightCols(nv - rank);
}

// Vc from a complete QR of Jc^T (full row rank), else the SVD.
inline MatrixXd nullspace_basis_qr(const MatrixXd & jc) {
  const Eigen::Index nv = jc.cols(), k = jc.rows();
  if (k == 0) return MatrixXd::Identity(nv, nv);
  if (k >= nv) return nullspace_basis(jc);
  Eigen::HouseholderQR<MatrixXd> qr(jc.transpose());
  const VectorXd diag = qr.matrixQR().diagonal().cwiseAbs();
  if (diag.minCoeff() <= kRankRtol * diag.maxCoeff()) return nullspace_basis(jc);
  const MatrixXd q = qr.householderQ();
  return q.rightCols(nv - k);
}

// P = ((S Vc)^+)^T Vc^T (Eq. 3) from an explicit basis, n x nv (wbmc.gravity.projector_eq3_basis).
inline MatrixXd projector_eq3_basis(const MatrixXd & jc, Eigen::Index n) {
  const Eigen::Index nv = jc.cols(), nb = nv - n;
  const MatrixXd vc = nullspace_basis_qr(jc);
  const MatrixXd b = vc.bottomRows(n);
  const MatrixXd vb = vc.topRows(nb);
  if (b.cols() <= n) {
    const MatrixXd g = MatrixXd::Identity(nb, nb) - vb * vb.transpose();
    Eigen::FullPivLU<MatrixXd> lu(g);
    if (lu.isInvertible()) {
      const MatrixXd x = lu.inverse();
      if (x.cwiseAbs().maxCoeff() < 1.0 / kRankRtol)
        return b * vc.transpose() + (b * vb.transpose()) * x * (vb * vc.transpose());
    }
  }
  return pinv(b).transpose() * vc.transpose();
}

// Eq. 3 without a basis (wbmc.gravity.ContactProjection): P = S Nc + (S Nc Sb^T) X (Sb Nc),
// X = (I_6 - Sb Nc Sb^T)^-1, and the KKT solve the effort gradient needs.
// With L L^T = Jc Jc^T (Cholesky) and Y = L^-1 Jc, Nc = I - Y^T Y: one k x k factorization,
// one triangular solve and a symmetric rank-k update; buffers reused from tick to tick.
// Only the columns of Jc that are not all zero enter (the base's and the joints between the
// base and a support: a leg's, not an arm's): where a column c of Jc is zero, row and column c
// of Nc are e_c, so P is the identity on such a joint (row and column) and X Sb Nc is zero in
// its column. The factorization runs on those m columns (m = 18 of 35 for COMAN's two soles)
// and P f is the identity plus the reduced rows; exact, not an approximation.
// Contacts that do not hold the base (a lone point foot: the base turns freely about it, X has
// no inverse; a pivot of I_6 - Sb Nc Sb^T's LU below kRankRtol of the largest) take P from the
// explicit basis (projector_eq3_basis, as wbmc.state does) and have no KKT solve (kkt()).
struct ContactProjection {
  Eigen::Index n = 0, nv = 0, nb = 0, k = 0, m = 0;
  std::vector<Eigen::Index> cols;  // Jc's columns not all zero, the base's first (ascending)
  MatrixXd jr;        // k x m: those columns of Jc
  MatrixXd gram;      // Jc Jc^T
  Eigen::LLT<MatrixXd> gram_llt;
  MatrixXd y;         // L^-1 Jc (reduced)
  MatrixXd nc;        // Nc on the reduced columns, m x m
  MatrixXd gram_base; // I_6 - Sb Nc Sb^T
  Eigen::PartialPivLU<MatrixXd> base_lu;
  MatrixXd mu_base;   // X Sb Nc on the reduced columns, nb x m
  MatrixXd p_rows;    // P's rows of the reduced joints on the reduced columns, (m - nb) x m
  bool holds = true;  // the contacts hold the base (else p_basis is P)
  MatrixXd p_basis;   // n x nv, when they do not
  mutable VectorXd f_r, p_f_r, residual_r, jc_residual;

  void compute(const Eigen::Ref<const MatrixXd> & jc_in, Eigen::Index n_joints) {
    n = n_joints;
    nv = jc_in.cols();
    nb = nv - n;
    k = jc_in.rows();
    cols.clear();
    holds = true;
    if (k == 0) {
      m = 0;
      return;
    }
    for (Eigen::Index c = 0; c < nv; ++c)
      if (c < nb || !jc_in.col(c).isZero(0.0)) cols.push_back(c);
    m = (Eigen::Index)cols.size();
    jr.resize(k, m);
    for (Eigen::Index i = 0; i < m; ++i) jr.col(i) = jc_in.col(cols[i]);
    gram.resize(k, k);
    gram.setZero();
    gram.selfadjointView<Eigen::Lower>().rankUpdate(jr);
    gram_llt.compute(gram);
    y = jr;
    gram_llt.matrixL().solveInPlace(y);
    nc.setIdentity(m, m);
    nc.selfadjointView<Eigen::Lower>().rankUpdate(y.transpose(), -1.0);
    nc.triangularView<Eigen::StrictlyUpper>() = nc.transpose();
    gram_base = -nc.topLeftCorner(nb, nb);
    gram_base.diagonal().array() += 1.0;
    base_lu.compute(gram_base);
    // (I_6 - Sb Nc Sb^T is symmetric with eigenvalues in [0, 1]: a pivot of its LU below
    // kRankRtol of the largest is a zero eigenvalue; cheaper than rcond(), which solves with
    // the LU again, every tick)
    const auto pivots = base_lu.matrixLU().diagonal().cwiseAbs();
    if (!(pivots.minCoeff() > kRankRtol * pivots.maxCoeff())) {
      holds = false;
      p_basis = projector_eq3_basis(jc_in, n);
      return;
    }
    mu_base = base_lu.solve(nc.topRows(nb));
    p_rows = nc.bottomRows(m - nb);
    p_rows.noalias() += nc.bottomLeftCorner(m - nb, nb) * mu_base;
  }

  bool in_flight() const { return k == 0; }
  bool kkt() const { return k > 0 && holds; }  // solve() is defined

  // P f (n) for a generalized force f (nv): f's joint part, the reduced rows replaced.
  template <typename Out>
  void apply(const Eigen::Ref<const VectorXd> & f, Out && tau) const {
    if (!holds) {
      tau.noalias() = p_basis * f;
      return;
    }
    tau = f.tail(n);
    if (k == 0) return;
    gather(f);
    p_f_r.noalias() = p_rows * f_r;
    for (Eigen::Index r = 0; r < m - nb; ++r) tau(cols[nb + r] - nb) = p_f_r(r);
  }

  // mu (nv; S mu = P f, Jc mu = 0) and lambda (k) for a generalized force f.
  void solve(const Eigen::Ref<const VectorXd> & f, VectorXd & mu, VectorXd & lam) const {
    mu.resize(nv);
    apply(f, mu.tail(n));  // (gathers f_r)
    mu.head(nb).noalias() = mu_base * f_r;
    residual_r = f_r;  // f - [0; P f] on the reduced columns (zero on the others' joints)
    for (Eigen::Index i = nb; i < m; ++i) residual_r(i) -= mu(cols[i]);
    jc_residual.noalias() = jr * residual_r;
    lam = gram_llt.solve(jc_residual);
  }

 private:
  void gather(const Eigen::Ref<const VectorXd> & f) const {
    f_r.resize(m);
    for (Eigen::Index i = 0; i < m; ++i) f_r(i) = f(cols[i]);
  }
};

}  // namespace wbmc
