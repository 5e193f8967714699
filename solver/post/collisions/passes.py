"""One §6.1 pass: every contact found becomes a linear row on the positions,
solved together on the subgraph of the trajectories they touch (E_T of Eq. 6
plus a weak spring), exactly, through the dual QP."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded
from scipy.sparse.csgraph import connected_components

from ...features import make_features
from .contacts import Trajectories, _Found
from .qp import _dual_qp

EPS = 1e-2          # weight of the spring to the current positions, relative to diag(H)
MU_CAP = 10.0       # a push is at most this many times what max_move alone needs


def _subgraph_hessian(tr: Trajectories, z, in_sub, loc, nf):
    """(rows, cols, values) of H, the real form of Eq. 6's Hermitian matrix on
    the free vertices of the chains `in_sub` (`loc`: vertex -> column, nf of
    them), plus the weak spring EPS to the current positions."""
    # Eq. 6 on the subgraph: temporal features of the involved chains, local
    # coordinates from the current positions (zero energy at d = 0)
    g = tr.g
    sel = in_sub[g.vagent[tr.tri_v]]
    f = make_features(z, tr.tri_u[sel], tr.tri_v[sel], tr.tri_w[sel])
    c = np.where(f.degenerate, 0.5, f.c)
    sw = np.sqrt(f.weight)
    K = len(f)
    rows = np.repeat(np.arange(K), 3)
    cols = loc[np.stack([f.u, f.w, f.v], axis=1).ravel()]
    vals = (np.stack([1 - c, c, -np.ones(K)], axis=1) * sw[:, None]).ravel()
    ok = cols >= 0
    A = sp.csr_matrix((vals[ok], (rows[ok], cols[ok])), shape=(K, nf))
    M = (A.conj().T @ A).tocoo()
    # real form of the Hermitian M on x = (Re d_0, Im d_0, Re d_1, ...):
    # M_kl = a + ib  ->  [[a, -b], [b, a]]
    k, l, a_, b_ = M.row, M.col, M.data.real, M.data.imag
    hi = np.concatenate([2 * k, 2 * k, 2 * k + 1, 2 * k + 1])
    hj = np.concatenate([2 * l, 2 * l + 1, 2 * l, 2 * l + 1])
    hv = np.concatenate([a_, -b_, b_, a_])
    n = 2 * nf
    dg = np.zeros(n)
    np.add.at(dg, hi[hi == hj], hv[hi == hj])
    scale = float(dg.mean()) if n and dg.mean() > 0 else 1.0
    # EPS: a weak spring to the current positions (see the module docstring)
    hi = np.concatenate([hi, np.arange(n)])
    hj = np.concatenate([hj, np.arange(n)])
    hv = np.concatenate([hv, EPS * np.maximum(dg, scale)])
    return hi, hj, hv


def _solve_clusters(g, fv, n, hi, hj, hv, C, ra, hR, max_move):
    """x (n,) minimizing x^T H x / 2 subject to the rows C x >= hR (each push
    capped by MU_CAP), and the most QP rounds any cluster took.  ra (m, 4): the
    individual of each row's free vertices, -1 for none."""
    m = C.shape[0]
    up = hi <= hj
    bw = int((hj[up] - hi[up]).max()) if up.any() else 0
    ab = np.zeros((bw + 1, n))                    # upper banded storage of H
    np.add.at(ab, (bw + hi[up] - hj[up], hj[up]), hv[up])
    # H is block diagonal, one block per chain (contiguous: chain after chain), so
    # rows that share no trajectory are independent: solve each cluster of
    # linked rows on its own chains.
    agent_of_col = np.repeat(g.vagent[fv], 2)
    starts = np.r_[0, np.nonzero(np.diff(agent_of_col))[0] + 1]
    ends = np.r_[starts[1:], n]
    chain_of_agent = np.full(g.N, -1)
    chain_of_agent[agent_of_col[starts]] = np.arange(len(starts))
    rk, ck = np.nonzero(ra >= 0)
    inc = sp.csr_matrix((np.ones(len(rk)), (rk, m + chain_of_agent[ra[rk, ck]])),
                        shape=(m + len(starts), m + len(starts)))
    _, label = connected_components(inc, directed=False)
    label = label[:m]
    x = np.zeros(n)
    rounds = 0
    order = np.argsort(label, kind="stable")
    bounds = np.r_[0, np.nonzero(np.diff(label[order]))[0] + 1, m]
    for b0, b1 in zip(bounds[:-1], bounds[1:]):
        rows_c = order[b0:b1]
        chains = np.unique(chain_of_agent[ra[rows_c][ra[rows_c] >= 0]])
        cols_c = np.concatenate([np.arange(starts[q], ends[q]) for q in chains])
        Cc = C[rows_c][:, cols_c]
        Z = cho_solve_banded((cholesky_banded(ab[:, cols_c]), False), Cc.T.toarray())  # H^-1 C^T
        # the Schur complement C H^-1 C^T.  (Sparse-times-dense on purpose: a
        # dense product of such small matrices goes to multithreaded BLAS, which
        # was ~100x slower on a loaded 2-core machine.)
        S = np.asarray(Cc @ Z)
        S = (S + S.T) / 2
        cap = MU_CAP * max_move / np.maximum(np.diag(S), 1e-300)
        mu, k = _dual_qp(S, hR[rows_c], cap)
        rounds = max(rounds, k)
        x[cols_c] += Z @ mu
    return x, rounds


def _solve_pass(tr: Trajectories, z, held, found: _Found, max_move: float, max_rows: int = 10**9):
    """Displacement (V,) complex of one pass; also the mask of rows that could act
    (a row whose vertices are all held cannot)."""
    g = tr.g
    V = g.V
    verts, coef = found.verts, found.coef
    used = verts >= 0
    vv = np.where(used, verts, 0)
    h = found.target - (np.where(used, coef * z[vv], 0)).sum(axis=1).real
    reach = np.where(used & ~held[vv], np.abs(coef), 0).sum(axis=1)
    movable = reach > 0
    # a row whose free vertices have small weights (a contact right next to a held
    # vertex) would need a huge move of them: ask for at most max_move this pass
    h = np.minimum(h, max_move * reach)
    if not movable.any():
        return np.zeros(V, complex), movable, {"rows": 0, "unknowns": 0, "qp_rounds": 0}
    R = np.nonzero(movable)[0]
    if len(R) > max_rows:                          # worst first; the rest wait a pass
        R = np.sort(R[np.argsort(-h[R], kind="stable")[:max_rows]])
    agents = np.unique(g.vagent[vv[R][used[R]]])
    in_sub = np.zeros(g.N, bool)
    in_sub[agents] = True
    free = in_sub[g.vagent] & ~held
    fv = np.nonzero(free)[0]
    fv = fv[np.lexsort((g.vsample[fv], g.vagent[fv]))]   # chain after chain: banded
    nf = len(fv)
    loc = np.full(V, -1)
    loc[fv] = np.arange(nf)
    hi, hj, hv = _subgraph_hessian(tr, z, in_sub, loc, nf)
    n = 2 * nf
    # constraint rows: Re(c d) = Re(c) dx - Im(c) dy
    m = len(R)
    lv = loc[vv[R]]
    cc = np.where(used[R], coef[R], 0)
    ok = lv >= 0
    rr = np.repeat(np.arange(m), 4).reshape(m, 4)[ok]
    C = sp.csr_matrix((np.concatenate([cc.real[ok], -cc.imag[ok]]),
                       (np.concatenate([rr, rr]), np.concatenate([2 * lv[ok], 2 * lv[ok] + 1]))),
                      shape=(m, n))
    ra = np.where(used[R] & (lv >= 0), g.vagent[vv[R]], -1)        # (m, 4) individuals with free vertices
    x, rounds = _solve_clusters(g, fv, n, hi, hj, hv, C, ra, h[R], max_move)
    d = np.zeros(V, complex)
    d[fv] = x[0::2] + 1j * x[1::2]
    return d, movable, {"rows": m, "unknowns": n, "qp_rounds": rounds}

