"""Floating-base gravity compensation through the contact null space (paper Sec. II.A).

``tau_GC = P h`` with ``P = (Nc S^T)^+ Nc`` (Eq. 2), ``Nc = I - Jc^+ Jc``, or, with ``Vc`` an
orthonormal basis of null(Jc) and ``B = S Vc``, ``P = ((S Vc)^+)^T Vc^T`` (Eq. 3).

``P h`` is also the minimum-norm ``tau`` of ``S^T tau + Jc^T lambda = h``: its KKT system with
``tau = S mu`` is ``[[S^T S, Jc^T], [Jc, 0]] [mu; lambda] = [h; 0]``. :class:`ContactKKT`
solves it with the base rows eliminated (a (6 + k) system); the effort gradient
(:mod:`wbmc.effort`) needs exactly that factorization.

Conventions: ``S = [0_(n x 6) I_n]``; generalized forces are in pinocchio's coordinates;
contact Jacobians are 6D, in each sole's LOCAL frame (the null space does not depend on
the frame the rows are written in).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

GcMethod = Literal["eq2", "eq3", "kkt"]
GC_METHODS: tuple[str, ...] = ("eq2", "eq3", "kkt")

# Rank tolerance (relative to the largest singular value). numpy's default pinv tolerance
# (1e-15) inverts the six ~1e-15 singular values of Nc S^T that are exactly zero in double
# support and returns torques off by ~100 N m (the rank trap of Eq. 2).
RANK_RTOL = 1e-10
# Contact rows a robot cannot load independently: H1's legs (no ankle roll) both pass a
# lateral force through their hips with no joint torque, so double support's 12 rows have
# rank 11 (smallest singular value 1.6e-9 of 2.8). Eq. 3's projector depends only on the rows'
# span; a direction whose singular value is below this fraction of the largest is dropped.
CONTACT_RANK_RTOL = 1e-6


def nullspace_basis(jc: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Orthonormal basis ``Vc`` (nv x r) of null(Jc), from an SVD of Jc (rank by ``rtol``)."""
    nv = jc.shape[1]
    if jc.shape[0] == 0:
        return np.eye(nv)
    _, sv, vt = np.linalg.svd(jc)
    rank = int(np.sum(sv > rtol * sv[0])) if sv.size else 0
    return vt[rank:].T


def nullspace_basis_qr(jc: np.ndarray) -> np.ndarray:
    """``Vc`` from a complete QR of Jc^T; valid when Jc has full row rank (flat feet do)."""
    nv = jc.shape[1]
    k = jc.shape[0]
    if k == 0:
        return np.eye(nv)
    if k >= nv:
        return nullspace_basis(jc)
    qmat, rmat = np.linalg.qr(jc.T, mode="complete")
    diag = np.abs(np.diag(rmat))
    if diag.min() <= RANK_RTOL * diag.max():  # rank deficient: QR does not reveal rank
        return nullspace_basis(jc)
    return qmat[:, k:]


def projector_eq2(jc: np.ndarray, n: int, rtol: float = RANK_RTOL) -> np.ndarray:
    """``P = (Nc S^T)^+ Nc`` (Eq. 2), n x nv, pseudo-inverses with rank tolerance ``rtol``."""
    nv = jc.shape[1]
    nc = np.eye(nv) if jc.shape[0] == 0 else np.eye(nv) - np.linalg.pinv(jc, rcond=rtol) @ jc
    nc_st = nc[:, nv - n :]  # Nc S^T
    return np.linalg.pinv(nc_st, rcond=rtol) @ nc


def projector_eq3_basis(jc: np.ndarray, n: int) -> np.ndarray:
    """``P = ((S Vc)^+)^T Vc^T`` (Eq. 3) from an explicit basis Vc, n x nv (any rank of Jc).

    With ``B = S Vc`` (n x r) of full column rank (double and single support),
    ``(B^+)^T = B (B^T B)^-1``. Because Vc is orthonormal, ``B^T B = I - Vb^T Vb`` with
    ``Vb`` Vc's 6 base rows, and the Woodbury identity turns the r x r inverse into a 6 x 6 one:
    ``(B^T B)^-1 = I + Vb^T (I_6 - Vb Vb^T)^-1 Vb``. In flight (r = nv > n) the
    pseudo-inverse gives the least-squares answer ``P = S``.
    """
    nv = jc.shape[1]
    vc = nullspace_basis_qr(jc)
    b = vc[nv - n :]
    vb = vc[: nv - n]
    if b.shape[1] <= n:
        try:
            x = np.linalg.inv(np.eye(nv - n) - vb @ vb.T)  # singular iff B loses column rank
        except np.linalg.LinAlgError:
            x = None
        if x is not None and np.abs(x).max() < 1.0 / RANK_RTOL:
            return b @ vc.T + (b @ vb.T) @ x @ (vb @ vc.T)
    return np.linalg.pinv(b, rcond=RANK_RTOL).T @ vc.T


def gram_pinv(gram: np.ndarray, rtol: float = CONTACT_RANK_RTOL) -> tuple[np.ndarray, int]:
    """(``(Jc Jc^T)^-1``, k) for a Gram matrix of full rank k; for one whose rows are
    (nearly) dependent, its pseudo-inverse without the directions of singular values below
    ``rtol`` times the largest (eigenvalues below ``rtol^2``), and the rank kept.

    The eigendecomposition runs only when the plain inverse may be ill-conditioned: with k
    rows, ``cond_2(G) <= k^2 max|G| max|G^-1|``, so below ``1 / rtol^2`` every eigenvalue is
    kept and the inverse is the answer the decomposition would give."""
    k = gram.shape[0]
    try:
        inverse = np.linalg.inv(gram)
    except np.linalg.LinAlgError:
        inverse = None
    if inverse is not None and k * k * np.abs(gram).max() * np.abs(inverse).max() < 1.0 / (
        rtol * rtol
    ):
        return inverse, k
    w, u = np.linalg.eigh(gram)
    keep = w > (rtol * rtol) * w[-1]
    if keep.all():
        return (np.linalg.inv(gram) if inverse is None else inverse), k
    ur = u[:, keep]
    return (ur / w[keep]) @ ur.T, int(keep.sum())


class ContactProjection:
    """Eq. 3 without a null-space basis: everything from ``Nc = Vc Vc^T``.

    With ``B = S Vc`` of full column rank, ``P = B (B^T B)^-1 Vc^T``; as Vc is orthonormal,
    ``B^T B = I - Vb^T Vb`` (``Vb``: Vc's 6 base rows), and the Woodbury identity gives
    ``(B^T B)^-1 = I + Vb^T X Vb`` with ``X = (I_6 - Vb Vb^T)^-1``. Every product of Vc's
    blocks is a block of ``Nc = I - Jc^T (Jc Jc^T)^-1 Jc``, so

        P = S Nc + (S Nc S_b^T) X (S_b Nc),   X = (I_6 - S_b Nc S_b^T)^-1

    (``S_b = [I_6 0]``): one k x k and one 6 x 6 inverse per tick, no QR, no SVD, no
    pseudo-inverse. It also solves the KKT system of ``min |tau|^2 s.t. S^T tau + Jc^T
    lambda = f`` (:meth:`solve`): ``mu = [X S_b Nc f; P f]``, ``lambda = (Jc Jc^T)^-1 Jc
    (f - S^T P f)``, which the effort gradient needs. Requires Jc of full row rank (flat feet
    in contact); see :func:`projector_eq3` for the general case.
    """

    def __init__(self, jc: np.ndarray, n: int) -> None:
        nv = jc.shape[1]
        nb = nv - n
        self.jc = jc
        if jc.shape[0] == 0:
            self.p = np.hstack([np.zeros((n, nb)), np.eye(n)])
            self.gram_inv = None
            self.mu_base = None
            return
        self.gram_inv, self.rank = gram_pinv(jc @ jc.T)  # (Jc Jc^T)^-1, or its pseudo-inverse
        nc = jc.T @ self.gram_inv @ jc  # Jc^+ Jc; Nc = I - this
        np.negative(nc, out=nc)
        nc.flat[:: nv + 1] += 1.0  # Nc = I - Jc^+ Jc, in place
        gram_base = -nc[:nb, :nb]
        gram_base.flat[:: nb + 1] += 1.0  # I_6 - S_b Nc S_b^T
        if np.linalg.cond(gram_base) > 1.0 / RANK_RTOL:  # (a lone point foot: the base is free
            # to turn about it, X does not exist; inv() may not see it in the rounding)
            raise np.linalg.LinAlgError("the contacts do not hold the base: X has no inverse")
        self.mu_base = np.linalg.inv(gram_base) @ nc[:nb]  # X S_b Nc: f -> mu_b
        self.p = nc[nb:] + nc[nb:, :nb] @ self.mu_base

    def solve(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``mu`` (nv, ``S mu = tau = P f``, ``Jc mu = 0``) and ``lambda`` (k) for force f."""
        if self.mu_base is None or self.gram_inv is None:
            raise ValueError("no contact: the KKT system is singular in flight")
        tau = self.p @ f
        nb = self.mu_base.shape[0]
        residual = f.copy()
        residual[nb:] -= tau
        lam = self.gram_inv @ (self.jc @ residual)
        return np.concatenate([self.mu_base @ f, tau]), lam


def projector_eq3(jc: np.ndarray, n: int) -> np.ndarray:
    """``P`` of Eq. 3 (n x nv): :class:`ContactProjection` when Jc has full row rank, else
    the explicit-basis form :func:`projector_eq3_basis` (rank-deficient or stacked rows)."""
    k = jc.shape[0]
    if 0 < k < jc.shape[1]:
        try:
            proj = ContactProjection(jc, n)
            if np.isfinite(proj.p).all():
                return proj.p
        except np.linalg.LinAlgError:
            pass
    return projector_eq3_basis(jc, n)


class ContactKKT:
    """The KKT system of ``min |tau|^2  s.t.  S^T tau + Jc^T lambda = r``, base rows eliminated.

    With ``mu = [mu_b; mu_j]`` (``tau = mu_j``), ``Jc = [Jb Jj]`` and a right-hand side
    ``[r_b; r_j; r_c]`` (the generalized force and a constraint row ``Jc mu = r_c``):
    ``mu_j = r_j - Jj^T lambda`` and ``[[0, Jb^T], [Jb, -Jj Jj^T]] [mu_b; lambda] =
    [r_b; r_c - Jj r_j]``. The (6 + k) matrix is inverted once per tick.
    """

    def __init__(self, jc: np.ndarray) -> None:
        k = jc.shape[0]
        if k == 0:
            raise ValueError("ContactKKT needs at least one contact (flight has no KKT system)")
        self.jc = jc
        self.jb = jc[:, :6]
        self.jj = jc[:, 6:]
        kmat = np.zeros((6 + k, 6 + k))
        kmat[:6, 6:] = self.jb.T
        kmat[6:, :6] = self.jb
        kmat[6:, 6:] = -self.jj @ self.jj.T
        self.kinv = np.linalg.inv(kmat)

    def solve(
        self, r_b: np.ndarray, r_j: np.ndarray, r_c: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Returns ``mu`` (nv) and ``lambda`` (k) for the right-hand side ``[r_b; r_j; r_c]``."""
        rhs_c = -self.jj @ r_j if r_c is None else r_c - self.jj @ r_j
        sol = self.kinv @ np.concatenate([r_b, rhs_c])
        lam = sol[6:]
        mu = np.concatenate([sol[:6], r_j - self.jj.T @ lam])
        return mu, lam

    def projector(self) -> np.ndarray:
        """``P`` (n x nv) from the KKT form: ``P f = f_j - Jj^T lambda(f)``; equals Eqs. 2-3."""
        a = self.kinv[6:, :6]
        c = self.kinv[6:, 6:]
        n = self.jj.shape[1]
        p = np.empty((n, 6 + n))
        p[:, :6] = -self.jj.T @ a
        p[:, 6:] = np.eye(n) + self.jj.T @ c @ self.jj
        return p


def projector(jc: np.ndarray, n: int, method: GcMethod = "eq3") -> np.ndarray:
    """The contact-consistent projection ``P`` (n x nv) by ``method`` (default Eq. 3)."""
    if method == "eq3":
        return projector_eq3(jc, n)
    if method == "eq2":
        return projector_eq2(jc, n)
    if method == "kkt":
        if jc.shape[0] == 0:
            return projector_eq3(jc, n)
        return ContactKKT(jc).projector()
    raise ValueError(f"gc method must be one of {GC_METHODS}, got {method!r}")


def gravity_compensation(p: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``tau_GC = P h`` (Eq. 2/3), h = g(q) plus any known ``J_ext^T F_ext``."""
    return p @ h
