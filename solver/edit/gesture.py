"""The drag preview of a large cluster (pieces.py): one point moved from an exact
answer, without a back-substitution per move (issue 17).

During a drag the constraint structure is fixed and only the handle's target
moves, by delta = dx + i dy from the base (the last exact answer).  Then

* step 1 (Eq. 4) is affine in delta and exact:  d1 = d1_0 + W_x dx + W_y dy,
  W_j = Z1 S1^-1 e_j (the Schur response to the handle's rows, no solve);
* the Eq. 8 fits are exact: r = x / |x| with x = x_0 + U_x dx + U_y dy,
  U_j = Gf W_j (per triangle, no solve), and so is Eq. 10's b2 = Y r - y0;
* step 2 (Eq. 9) is minimized in a small space: d = d_T + B c, where
  d_T = d_0 + D_x dx + D_y dy is step 2's first-order response and
  B = [H_xx, H_xy, H_yy] its second-order one (each the Schur solve of
  Y r_j or Y r_jk, r's derivatives in delta: phi = arg x, r_j = i r phi_j,
  r_jk = i r phi_jk - r phi_j phi_k, phi_j = Im(U_j / x),
  phi_jk = -Im(U_j U_k / x^2)); c is the Galerkin minimizer of E2 there,
  (B^H L2 B) c = B^H (b2 - L2 d_T), with B^H Y and the rest precomputed.

Five step-2 back-substitutions per gesture, solved with the exact answer it
starts from (pieces.py: in the same multi-column back-substitution as step
2's right-hand side, at the new set or the exact answer after a release); a
move is vector work on the cluster's vertices and triangles.  Measured on
real-structured x17's 11 465-vertex piece (by finite differences of the exact answer, bench drag):
0.004 % RMS (0.04 % max) of the handle's displacement off the exact answer at
1.4 m, 0.26 % (2.7 %) at 5.8 m, 1.2 % (13 %) at 9.4 m; the first-order
response alone 6.5 % (73 %) at 5.8 m.  The exact answer follows on release.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class Gesture:
    """Precomputed responses of one cluster to one point's target, around a base.

    cl : pieces.Cluster; base : (d1_0, d_0, dK_0) the exact answer there (on the
    cluster's vertices, and its point targets); q : the point's index among the
    cluster's point constraints; pre : `responses(...)` plus L_A^-1 of their
    step-2 right-hand sides (n, 5), when the caller solved those with its own
    step-2 back-substitution (pieces.py, at the exact answer of a new set).
    """

    def __init__(self, cache, cl, base, q, pre=None):
        pr = cache.problem
        d1_0, d_0, dK_0 = base
        self.q, self.dK0, self.at = q, complex(dK_0[q]), cl.K_at
        self.d1_0, self.d_0 = d1_0, d_0
        if pre is None:
            W, U, x0, Yd = self.responses(cache, cl, d1_0, q)
            raw = cl.raw(cache, 2, Yd)
        else:
            W, U, x0, Yd, raw = pre
        # step 2's Schur solves of Y r_j (unit on the handle's x or y row) and
        # Y r_jk (no row): one five-column back-substitution per piece
        X = self._affine(cache, cl, 2, raw, [2 * q, 2 * q + 1, None, None, None], q,
                         [1.0, 1j, 0.0, 0.0, 0.0])
        D, B = [X[:, 0], X[:, 1]], X[:, 2:]
        if len(cl.pieces) == 1:
            L2 = cache.matrix(cl.pieces[0], 2)
        else:
            L2 = sp.block_diag([cache.matrix(p, 2) for p in cl.pieces], format="csr")
        BH = B.conj().T
        L2B = L2 @ B
        self.G = BH @ L2B
        self.C = (cl.Y.conj().T @ B).conj().T                       # B^H Y, (3, groups)
        const = BH @ cl.y0 + L2B.conj().T @ d_0
        if pr.b_extra[2] is not None:
            const = const - BH @ pr.b_extra[2][cl.verts]
        self.const = const
        self.P = [L2B.conj().T @ Dj for Dj in D]
        self.W, self.U, self.D, self.B, self.x0 = W, U, D, B, x0

    @classmethod
    def responses(cls, cache, cl, d1_0, q):
        """(W, U, x0, Yd): step 1's exact response to the handle (no solve), the
        fits' first derivatives and base, and the step-2 right-hand sides (n, 5)
        Y r_x, Y r_y, Y r_xx, Y r_xy, Y r_yy whose solves make D and B."""
        W = list(cls._affine(cache, cl, 1, np.zeros((len(cl.verts), 2), complex), [2 * q, 2 * q + 1], q,
                             [1.0, 1j]).T)
        U = [cl.Gf @ w for w in W]
        x0 = cl.Gf @ d1_0 + cl.x0
        r0 = x0 / np.where(np.abs(x0) > 1e-300, np.abs(x0), 1.0)
        ph = [np.imag(u / np.where(x0 != 0, x0, 1)) for u in U]
        dr = [1j * r0 * ph[0], 1j * r0 * ph[1]]                    # r_x, r_y
        for j, k in ((0, 0), (0, 1), (1, 1)):                       # r_xx, r_xy, r_yy
            pjk = -np.imag(U[j] * U[k] / np.where(x0 != 0, x0 * x0, 1))
            dr.append(1j * r0 * pjk - r0 * ph[j] * ph[k])
        return W, U, x0, np.stack([cl.Y @ x for x in dr], 1)

    @staticmethod
    def _affine(cache, cl, s, y, rows_on, q, at_handle):
        """The Schur solves of step s for columns whose back-substitutions
        L_A^-1 b are y (n, k), with a unit value on row rows_on[j] (None: none):
        y + Z S^-1 (e - Re(Gamma^H y)), the points exact (at_handle[j] on the
        handle, 0 on the others)."""
        st, _ = cl.step(cache, s)
        y = np.array(y, complex)
        if st.lu is not None:
            e = -(cl.GamH @ y).real
            for j, row in enumerate(rows_on):
                if row is not None:
                    e[row, j] += 1.0
            cl.correct(st, y, e)
        y[cl.K_at] = 0
        y[cl.K_at[q]] = at_handle
        return y

    def preview(self, dK):
        """(d1, d, r) on the cluster for point targets dK (only point q moved)."""
        delta = complex(dK[self.q]) - self.dK0
        dx, dy = delta.real, delta.imag
        d1 = self.d1_0 + self.W[0] * dx + self.W[1] * dy            # step 1, exact
        x = self.x0 + self.U[0] * dx + self.U[1] * dy                # Eq. 8 fits, exact
        ax = np.abs(x)
        r = np.where(ax > 1e-300, x / np.where(ax > 1e-300, ax, 1.0), 1.0)
        rhs = self.C @ r - self.const - self.P[0] * dx - self.P[1] * dy
        c = np.linalg.lstsq(self.G, rhs, rcond=1e-12)[0]           # Galerkin in B
        d = self.d_0 + self.D[0] * dx + self.D[1] * dy + self.B @ c
        d1[self.at] = dK
        d[self.at] = dK
        return d1, d, r
