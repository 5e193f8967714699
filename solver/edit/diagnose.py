"""Naming the constraints that cannot hold together (§4's KKT system singular).

The rows Re(gamma_j^H d) = h_j of a constraint set (layout.py) must be
linearly independent for the KKT system of §4 to have one solution.  When they
are not, some row is a combination of others, and then either its right-hand
side is the same combination of theirs (the rows are *redundant*: they repeat
each other) or it is not (they *conflict*: no positions satisfy them all,
e.g. two parallel lines 1 m apart on one vertex; issue 21).  Rows that are
almost dependent (two lines crossing at a hair's angle) are as bad: their
crossing moves by metres when a target moves by a millimetre, so they are
named too.

Independence is tested on the rows scaled to unit norm, so every gap below is
in metres (a combination of positions with unit-norm coefficients).

>>> import numpy as np
>>> cols = [(np.array([0]), np.array([1j])), (np.array([0]), np.array([1j]))]
>>> try:                       # y = 0 and y = 1 on vertex 0: parallel lines 1 m apart
...     check_independent(cols, ["line A", "line B"], 0, np.array([0.0, 1.0]))
... except Exception as e:
...     print(e)
redundant or conflicting constraints: line A; line B: they conflict, no position satisfies them together (off by 1 m)
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular

from ..errors import StvizError

# Rows whose unit-normalized Gram matrix has an eigenvalue ratio below DEPENDENT
# are dependent; below NEARLY, ill-determined (a ratio r is an angle of about
# sqrt(r) radians between two rows: 1e-5 and 1e-4).
DEPENDENT = 1e-10
NEARLY = 1e-8
# Rows this far from independent (an angle of about 0.01 rad, 0.6 degrees)
# whose common solution lies farther from the individuals than the scene is
# wide are named too: two lines 1 m apart at 0.06 degrees meet 1 km away.
ILL = 1e-4
# A dependent row whose right-hand side misses the combination by more than
# this (metres, after normalization) conflicts; within it, it is redundant.
GAP = 1e-9


def unit_cols(cols, n):
    """(n, len(cols)) complex: the columns gamma_j of (vertices, coefficients) pairs."""
    G = np.zeros((n, len(cols)), complex)
    for j, (vv, cc) in enumerate(cols):
        np.add.at(G[:, j], vv, cc)
    return G


def check_independent(cols, labels, n_points, h=None, extent=None):
    """StvizError naming dependent or nearly dependent rows, with whether they
    conflict and by how much; nothing if the rows are independent.

    cols : list of (vertices, gamma) rows; labels : a name per row; n_points :
    the first rows that are point constraints (x and y rows of distinct
    vertices); h : (rows,) right-hand sides (None: no verdict on the gap);
    extent : the scene's size (m): ill-conditioned rows whose solution lies
    farther than this are named.
    """
    m = len(cols)
    if not m:
        return
    cols, labels, n_points, h = _coupled(cols, labels, int(n_points), h)
    if not cols:
        return
    touched = np.unique(np.concatenate([vv for vv, _ in cols]))
    Gc = unit_cols([(np.searchsorted(touched, vv), cc) for vv, cc in cols], len(touched))
    nrm = np.linalg.norm(Gc, axis=0)
    Gn = Gc / nrm
    gram = (Gn.conj().T @ Gn).real
    ev = np.linalg.eigvalsh(gram)
    if ev[0] <= DEPENDENT * ev[-1]:
        raise_conflict(Gc, labels, n_points, h)
    if ev[0] <= NEARLY * ev[-1]:
        raise_conflict(Gc, labels, n_points, h, tol=NEARLY)
    if ev[0] <= ILL * ev[-1] and h is not None and extent is not None:
        _check_far(Gn, labels, n_points, h / nrm, extent)


def _coupled(cols, labels, n_points, h):
    """The rows that can depend on each other: every general row, and the point
    rows on vertices a general row touches (cols, labels, n_points, h of those,
    in their order).

    A point row on a vertex no general row touches is orthogonal to every other
    row (the point rows are the x and y unit rows of distinct vertices), so it
    adds an eigenvalue of exactly 1 to the unit-normalized Gram matrix.  That
    matrix has unit diagonal, so its smallest eigenvalue is <= 1 <= its
    largest: dropping those rows changes neither, nor which rows depend on
    which.  With only point rows nothing is left to test (a pinned plane of
    1 000 individuals built a 2 000 x 2 000 Gram matrix here: 24 s, issue 17)."""
    if len(cols) == n_points:
        return [], [], 0, None
    gen = cols[n_points:]
    touched = np.unique(np.concatenate([vv for vv, _ in gen]))
    pv = np.array([int(vv[0]) for vv, _ in cols[:n_points]], np.int64)
    keep = np.nonzero(np.isin(pv, touched))[0]
    idx = np.r_[keep, np.arange(n_points, len(cols))].astype(np.int64)
    if len(idx) == len(cols):
        return cols, labels, n_points, h
    return ([cols[i] for i in idx], [labels[i] for i in idx], len(keep),
            None if h is None else np.asarray(h, float)[idx])


def _check_far(G, labels, n_points, h, extent):
    """Name ill-conditioned rows whose minimal solution lies beyond `extent` (m)."""
    found = _dependent_set(G, n_points, ILL)
    if not found:
        return
    R = np.vstack([G[:, found].real, G[:, found].imag])
    x = np.linalg.lstsq(R.T, np.asarray(h, float)[found], rcond=None)[0]
    far = float(np.abs(x[:len(x) // 2] + 1j * x[len(x) // 2:]).max())
    if far > extent:
        names = "; ".join(dict.fromkeys(labels[i] for i in found))
        raise StvizError(f"redundant or conflicting constraints: {names}: they are nearly "
                         f"dependent (within about {np.sqrt(ILL):.0e} rad), and satisfying them "
                         f"together moves an individual {far:.3g} m, farther than the scene is "
                         f"wide ({extent:.3g} m)")


def _dependent_set(G, n_points, tol):
    """Indices of the first column of G (unit columns, in order) within `tol` of
    depending on earlier ones, with those it depends on; None if none does.
    The first `n_points` columns are orthonormal point rows, projected out first."""
    K = (G.conj().T @ G).real
    p = int(n_points)
    if p and not np.allclose(K[:p, :p], np.eye(p), atol=1e-12):
        p = 0
    C = K[:p, p:]
    S = K[p:, p:] - C.T @ C          # Gram of the other columns, point directions out
    L = np.zeros_like(S)
    for j in range(len(S)):
        y = solve_triangular(L[:j, :j], S[:j, j], lower=True) if j else np.zeros(0)
        dj = S[j, j] - y @ y
        if dj <= tol * max(K[p + j, p + j], 1e-300):
            coef = solve_triangular(L[:j, :j], y, lower=True, trans="T") if j else np.zeros(0)
            onpts = C[:, j] - C[:, :j] @ coef
            return [i for i in range(p) if abs(onpts[i]) > 1e-8] + \
                [p + i for i in range(j) if abs(coef[i]) > 1e-8] + [p + j]
        L[j, :j] = y
        L[j, j] = np.sqrt(max(dj, 0.0))
    return None


def _unit(label):
    return "m/s" if label.startswith("velocity") else "m"


def _verdict(G, found, h, tol, scale, labels):
    """How the rows `found` (last one dependent on the others) fail, in words; the
    gap in the units of the last row (scale: its norm before normalizing)."""
    if h is None:
        return ""
    R = np.vstack([G[:, found].real, G[:, found].imag])     # Re(g^H d) = Re(g).x + Im(g).y
    hf = np.asarray(h, float)[found]
    if tol > DEPENDENT:                                     # nearly dependent: how far they pull
        x = np.linalg.lstsq(R.T, hf, rcond=None)[0]
        return (f": they are nearly dependent (within {np.sqrt(tol):.0e} rad), so their common "
                f"solution is ill-determined: it lies {np.linalg.norm(x):.3g} m from where "
                f"the individuals are")
    w = np.linalg.lstsq(R[:, :-1], R[:, -1], rcond=None)[0] if len(found) > 1 else np.zeros(0)
    gap = abs(hf[-1] - w @ hf[:-1])
    if gap <= GAP * max(1.0, np.abs(hf).max()):
        return ": they are redundant, each repeats the others (drop one)"
    last = found[-1]
    return (f": they conflict, no position satisfies them together (off by "
            f"{gap * scale[last]:.3g} {_unit(labels[last])})")


def raise_conflict(G, labels, n_points=0, h=None, tol=DEPENDENT):
    """Raise a StvizError naming the rows (columns of G, in order) that depend on
    each other: the first that depends on earlier ones, with those.  h: the
    rows' right-hand sides (for the verdict).  With tol above DEPENDENT (rows
    nearly dependent), returns when no row is within tol of the others."""
    G = np.asarray(G, complex)
    nrm = np.linalg.norm(G, axis=0)
    scale = np.where(nrm > 0, nrm, 1.0)
    G = G / scale
    if h is not None:
        h = np.asarray(h, float) / scale
    found = _dependent_set(G, n_points, tol)
    if not found and tol > DEPENDENT:
        return                          # not nearly dependent by the ordered test
    if found:
        names = list(dict.fromkeys(labels[i] for i in found))
        told = "; ".join(names) if len(names) > 1 else f"{names[0]} (given more than once)"
        raise StvizError(f"redundant or conflicting constraints: {told}"
                         f"{_verdict(G, found, h, tol, scale, labels)}")
    raise StvizError("the constraints cannot be satisfied together: "
                     + "; ".join(sorted(set(labels))[:3]))


def check_repeat(old, new):
    """Two LinearConstraints with the same rows: given twice (same right-hand
    side) or a conflict (another one; the gap in metres)."""
    if np.array_equal(old.rhs, new.rhs):
        raise StvizError(f"{old.label} is given twice")
    gap = np.max(np.abs(old.rhs - new.rhs))
    raise StvizError(f"redundant or conflicting constraints: {old.label} (given twice): they "
                     f"conflict, no position satisfies them together (off by {gap:.3g} "
                     f"{_unit(old.label)})")
