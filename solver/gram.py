"""Paper §4's quadratic energies assembled from feature rows: the Hermitian
forms L = sum_r w |a_r . d|^2 over the rows of feature families (the rows of
`solver.features.feature_terms`), in one shared sparsity pattern, without
forming a feature matrix, and their products with a vector.  Used by
`solver.features` (which re-exports gram_matrices and gram_apply) and the
Problem (solver/edit/problem.py)."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .graph_runs import trim_heap

def _pairs(cols):
    """(k, l) position pairs of a family's rows (k < l): the off-diagonal terms."""
    p = len(cols)
    return [(k, l) for k in range(p) for l in range(k + 1, p)]


def _index_type(n: int):
    return np.int32 if n < 2 ** 31 - 1 else np.int64


def _pattern(families, V):
    """Pass 1 of gram_matrices: the upper-triangle pattern of every family's
    off-diagonal terms.  Returns (urow, ucol) of the distinct entries (row-major,
    sorted), grp (each term's entry, in the order pass 2 makes them) and
    touched (V,) bool (vertices in any row: the diagonal's pattern)."""
    touched = np.zeros(V, bool)
    counts = []
    for fam in families:                     # the terms' count, to fill one array
        cols = fam()[0]                      # the coefficients are not made (lazy) or not read
        for c in cols:
            touched[c] = True
        counts += [int(np.count_nonzero(cols[k] != cols[l])) for k, l in _pairs(cols)]
        del cols
    n = sum(counts)
    lo = np.empty(n, np.int32)               # V < 2^31 vertices
    hi = np.empty(n, np.int32)
    at, q = 0, 0
    for fam in families:
        cols = fam()[0]
        for k, l in _pairs(cols):
            ck, cl = cols[k], cols[l]
            m = counts[q]
            q += 1
            if m == len(ck):
                np.minimum(ck, cl, out=lo[at:at + m], casting="unsafe")
                np.maximum(ck, cl, out=hi[at:at + m], casting="unsafe")
            else:
                off = ck != cl
                lo[at:at + m] = np.minimum(ck, cl)[off]
                hi[at:at + m] = np.maximum(ck, cl)[off]
            at += m
        del cols
    # bucket by row and sort each row (scipy's coo -> csr), carrying each term's index
    indptr, ind, perm = _row_sorted(lo, hi, V)
    del lo, hi
    it = _index_type(n)
    first = np.ones(n, bool)                 # a new entry: a new column or a new row
    if n:
        first[1:] = ind[1:] != ind[:-1]
        st = indptr[:-1][indptr[:-1] < n]
        first[st] = True
    cf = np.cumsum(first, dtype=it)
    ucol = ind[first]
    del ind, first
    per_row = np.diff(np.r_[0, cf][np.asarray(indptr, np.int64)]) if n else np.zeros(V, np.int64)
    urow = np.repeat(np.arange(V, dtype=np.int32), per_row)
    grp = np.empty(n, it)
    cf -= 1
    grp[perm] = cf
    del perm, cf
    return urow, ucol, grp, touched


def _row_sorted(lo, hi, V):
    """(indptr, indices, perm): the entries (lo, hi) by row, each row's sorted by
    column, duplicates kept; perm[k] is the input index of sorted entry k
    (scipy's coo_tocsr and csr_sort_indices: a bucket pass and short sorts)."""
    n = len(lo)
    try:
        from scipy.sparse import _sparsetools
    except ImportError:  # pragma: no cover - scipy's internal module moved
        perm = np.lexsort((hi, lo))
        indptr = np.r_[0, np.cumsum(np.bincount(lo, minlength=V))]
        return indptr, hi[perm], perm
    idx = _index_type(max(n, V))
    indptr = np.empty(V + 1, idx)
    ind = np.empty(n, idx)
    perm = np.empty(n, idx)
    _sparsetools.coo_tocsr(V, V, n, lo.astype(idx, copy=False), hi.astype(idx, copy=False),
                           np.arange(n, dtype=idx), indptr, ind, perm)
    _sparsetools.csr_sort_indices(V, indptr, ind, perm)
    return indptr, ind, perm


def _conj_products(ak, al):
    """(real, imag) of conj(ak) al, imag None where both are real."""
    ck, cl = np.iscomplexobj(ak), np.iscomplexobj(al)
    if not ck and not cl:
        return ak * al, None
    if not cl:                                         # (p - iq) r
        im = ak.imag * al
        return ak.real * al, np.negative(im, out=im)
    if not ck:                                         # p (r + is)
        return ak * al.real, ak * al.imag
    p, q, r, s = ak.real, ak.imag, al.real, al.imag
    return p * r + q * s, p * s - q * r


def gram_matrices(families, V: int, n_out: int = 2, release=None):
    """Several Hermitian quadratic forms sum_r w_o |a_r . d|^2 over the rows of
    feature families, in one shared sparsity pattern, without forming a
    feature matrix (at 1M vertices the products A^H A of the feature matrices
    and their sums peaked at 6 GB) and without a Python loop over chunks or
    planes: each row's diagonal terms |a_k|^2 go to a bincount, its
    off-diagonal terms conj(a_k) a_l to the upper triangle's distinct entries
    (found once for all families by scipy's row bucketing, _pattern; one
    bincount per family and part, its terms in real arithmetic), and the lower
    triangle is their conjugate (L = A^H W A is Hermitian).

    families : list of callables, each returning (cols, coefs, weights) with
        cols/coefs as from `feature_terms` (coefs may be a callable making
        them: `feature_terms(f, lazy=True)`) and weights a tuple of n_out
        floats (that family's weight in each output); called twice (pattern,
        then values), so only one family's rows exist at a time.  A family of
        three columns [u, w, v] may return a fourth item, edge weights (n_out
        floats): the weights of its features' edge rows d_u - d_v and d_w - d_v
        (Eq. 10, `edge_terms`), summed on the family's own pattern terms (the
        edges' pairs are two of the three) -- what a separate `edge_terms`
        family gives, to the last bit, without its 2K rows in the pattern pass.
    release : optional callable, called as release(i) once family i's values
        are summed: the caller may let go of what only families 0..i read.
    Returns n_out (V, V) complex csr matrices sharing their index arrays
    (sorted indices; the pattern: every pair of vertices in one row, and the
    diagonal of every vertex in a row).
    """
    urow, ucol, grp, touched = _pattern(families, V)
    trim_heap()                              # the pattern pass's freed temporaries
    nu = len(urow)
    up_re = [np.zeros(nu) for _ in range(n_out)]
    up_im = [np.zeros(nu) for _ in range(n_out)]
    diag = [np.zeros(V) for _ in range(n_out)]
    at = 0
    from scipy.linalg.blas import daxpy
    for i, fam in enumerate(families):       # pass 2: the values, into the pattern
        item = fam()
        cols, coefs, weights = item[:3]
        edge_ws = [(o, float(w)) for o, w in enumerate(item[3]) if w] if len(item) > 3 else []
        aa = coefs() if callable(coefs) else coefs
        ws = [(o, float(w)) for o, w in enumerate(weights) if w]
        dsum = np.zeros(V)
        for k, c in enumerate(cols):
            a = aa[k]
            dsum += np.bincount(c, a.real ** 2 + a.imag ** 2 if np.iscomplexobj(a) else a * a, V)
        terms = {}                                     # pair -> (its grp slice, off mask or None)
        for k, l in _pairs(cols):
            ck, cl = cols[k], cols[l]
            re, im = _conj_products(aa[k], aa[l])     # entry (ck, cl); (cl, ck) holds its conjugate
            off = ck != cl
            if not off.all():                          # a row naming one vertex twice: its diagonal
                dsum += np.bincount(ck[~off], 2 * re[~off], V)
                re, ck, cl = re[off], ck[off], cl[off]
                im = None if im is None else im[off]
            else:
                off = None
            if im is not None:
                im = np.where(ck < cl, im, -im)        # the upper triangle's entry (min, max)
            g = grp[at:at + len(re)]
            terms[k, l] = (g, off)
            at += len(re)
            for part, acc in ((re, up_re), (im, up_im)):
                if part is None or not ws:
                    continue
                G = np.bincount(g, part, nu)
                for o, w in ws:
                    daxpy(G, acc[o], a=w)              # acc[o] += w * G, in place
                del G
            del re, im, ck, cl, off, g
        for o, w in ws:
            diag[o] += w * dsum
        if edge_ws:
            _edge_rows(cols, terms, edge_ws, diag, up_re, nu, V)
        del cols, coefs, aa, dsum, terms
        if release is not None:
            release(i)
    del grp
    return _hermitian(urow, ucol, up_re, up_im, diag, touched, V)


def _edge_rows(cols, terms, edge_ws, diag, up_re, nu, V):
    """gram_matrices' edge rows d_u - d_v, d_w - d_v of a family [u, w, v]
    (coefficients +-1): |.|^2 on the diagonal, -1 on the pairs (u, v) and
    (w, v), whose pattern terms the family's own pairs (0, 2), (1, 2) hold.
    Every sum is of small integers, so exact: the same values, in the same
    order into the outputs, as an `edge_terms` family."""
    from scipy.linalg.blas import daxpy
    u, w, v = cols
    dsum = (np.bincount(u, minlength=V) + np.bincount(w, minlength=V)
            + 2 * np.bincount(v, minlength=V)).astype(float)
    G = np.zeros(nu)
    for pair, end in (((0, 2), u), ((1, 2), w)):
        g, off = terms[pair]
        if off is not None:                            # a row d_x - d_x: -2 on x's diagonal
            dsum -= 2 * np.bincount(end[~off], minlength=V)
        G -= np.bincount(g, minlength=nu)
    for o, wt in edge_ws:
        diag[o] += wt * dsum
        daxpy(G, up_re[o], a=wt)


def _hermitian(urow, ucol, up_re, up_im, diag, touched, V):
    """The full matrices from their upper triangles and diagonals, in one csr
    pattern with sorted indices: row r is its lower entries (column r of the
    upper triangle, by scipy's csr -> csc, which keeps them sorted), its
    diagonal, then its upper entries -- placed, not sorted."""
    nu = len(urow)
    nd = touched.astype(np.int64)
    uptr = np.zeros(V + 1, np.int64)
    np.cumsum(np.bincount(urow, minlength=V), out=uptr[1:])
    n_up = np.diff(uptr)
    it = _index_type(max(nu, V))
    lptr = np.empty(V + 1, it)
    lrow = np.empty(nu, it)
    lsrc = np.empty(nu, it)
    from scipy.sparse import _sparsetools
    _sparsetools.csr_tocsc(V, V, uptr.astype(it), np.asarray(ucol, it), np.arange(nu, dtype=it),
                           lptr, lrow, lsrc)                  # column c of U: row c of its transpose
    n_lo = np.diff(lptr).astype(np.int64)
    indptr = np.zeros(V + 1, np.int64)
    np.cumsum(n_lo + nd + n_up, out=indptr[1:])
    nnz = int(indptr[-1])
    it2 = _index_type(max(nnz, V))
    start = indptr[:-1]
    pl = (np.repeat(start - lptr[:-1], n_lo) + np.arange(nu)).astype(it2)
    pu = (np.repeat(start + n_lo + nd - uptr[:-1], n_up) + np.arange(nu)).astype(it2)
    dv = np.nonzero(touched)[0]
    pd = start[dv] + n_lo[dv]
    indices = np.empty(nnz, it2)
    indices[pl] = lrow
    del lrow
    indices[pu] = ucol
    indices[pd] = dv
    indptr = indptr.astype(it2)

    def build(ur, ui, dg):
        data = np.empty(nnz, complex)
        data.real[pu] = ur
        data.imag[pu] = ui
        data.real[pl] = ur[lsrc]
        del ur
        low = ui[lsrc]
        del ui
        data.imag[pl] = np.negative(low, out=low)
        del low
        data.real[pd] = dg[dv]
        data.imag[pd] = 0.0
        M = sp.csr_matrix((data, indices, indptr), shape=(V, V))
        M.has_sorted_indices = True
        return M

    out = []
    while up_re:                              # each output's upper values go once placed
        out.append(build(up_re.pop(0), up_im.pop(0), diag.pop(0)))
    return out


def gram_apply(cols, coefs, V: int, z: np.ndarray) -> np.ndarray:
    """(A^H A) z for the rows (cols, coefs) of a feature family, without A."""
    r = sum(c * z[k] for k, c in zip(cols, coefs))
    out = np.zeros(V, complex)
    for k, c in zip(cols, coefs):
        np.add.at(out, k, np.conj(c) * r)
    return out
