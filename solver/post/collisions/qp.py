"""§6.1's pass as a quadratic program: the dual (non-negative least squares on
the Schur complement) and a box-constrained variant (see the package docstring)."""
from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import nnls

from ...errors import InternalError

DELTA = 1e-10       # ridge on the multipliers' system (exactly redundant rows)


def _dual_qp(S, h, cap):
    """0 <= mu <= cap minimizing mu^T S mu / 2 - h^T mu: the dual of the pass's QP.

    With x = H^-1 C^T mu the pass's problem  min x^T H x  s.t.  C x >= h  becomes
    this small dense problem on the multipliers (S = C H^-1 C^T, the Schur
    complement of the KKT system).  The rows are one-sided: solving them all as
    equalities would be wrong where rows are redundant (separating a-b and b-c
    already separates a-c more than asked) and for guard rows.  The bound `cap`
    on each multiplier (the largest push a contact may exert) keeps a pass
    bounded when its rows cannot all hold at once -- a person squeezed between
    a wall and a neighbour -- instead of throwing people away along a
    near-singular direction of S; such rows are met as far as the cap allows
    and come back in the next pass.

    Without the cap this is a non-negative least-squares problem: with
    S = L L^T it is min |L^T mu - L^-1 h|^2 over mu >= 0 (scipy's NNLS,
    Lawson-Hanson, finite).  If that solution exceeds a cap, a bounded active
    set finishes from it.  A tiny ridge on S gives exactly redundant rows a
    shared multiplier instead of a singular matrix.  Returns (mu, steps).
    """
    m = len(h)
    ridge = DELTA * max(float(np.mean(np.diag(S))), 1e-300)
    for _ in range(6):
        try:
            L = np.linalg.cholesky(S + ridge * np.eye(m))
            break
        except np.linalg.LinAlgError:
            ridge *= 100.0
    else:  # pragma: no cover - S is a Gram matrix; this would take a NaN
        raise InternalError("collision pass: the contact rows give a non-finite system")
    b = solve_triangular(L, h, lower=True)
    mu, _ = nnls(L.T, b, maxiter=50 * m + 100)
    if (mu <= cap).all():
        return mu, 1
    mu, k = _box_qp(S + ridge * np.eye(m), h, cap, np.minimum(mu, cap))
    return mu, 1 + k


def _box_qp(S, h, cap, mu, max_steps=None):
    """Primal active set for min mu^T S mu / 2 - h^T mu on 0 <= mu <= cap: each step
    solves for the free variables with the others at their bounds and either
    moves there, or walks until the first variable reaches a bound and fixes it;
    at a minimum over the free set it frees the bound variable whose gradient
    points inwards most.  The objective never increases, so it ends."""
    m = len(h)
    lo = mu <= 0
    up = mu >= cap
    mu = np.clip(mu, 0, cap)
    scale = max(float(np.abs(h).max()), 1e-300) * 1e-10
    max_steps = 4 * m + 10 if max_steps is None else max_steps
    for k in range(1, max_steps + 1):
        F = np.nonzero(~lo & ~up)[0]
        B = np.nonzero(lo | up)[0]
        if len(F):
            rhs = h[F] - S[np.ix_(F, B)] @ mu[B] if len(B) else h[F]
            target = np.linalg.solve(S[np.ix_(F, F)], rhs)
            step = target - mu[F]
            with np.errstate(divide="ignore", invalid="ignore"):
                a_lo = np.where(step < 0, -mu[F] / step, np.inf)
                a_up = np.where(step > 0, (cap[F] - mu[F]) / step, np.inf)
            a = np.minimum(a_lo, a_up)
            q = int(np.argmin(a))
            if a[q] < 1:
                mu[F] = mu[F] + a[q] * step
                if a_lo[q] <= a_up[q]:
                    mu[F[q]], lo[F[q]] = 0.0, True
                else:
                    mu[F[q]], up[F[q]] = cap[F[q]], True
                continue
            mu[F] = target
        g = S @ mu - h                            # gradient of the objective
        push = np.where(lo, -g, np.where(up, g, 0.0))
        q = int(np.argmax(push))
        if push[q] <= scale:
            return mu, k
        lo[q] = up[q] = False
    return mu, max_steps

