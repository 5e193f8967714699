"""What every strategy needs to know about a constraint set on a graph (§4).

Pieces of the graph: a connected piece no constraint touches stays exactly
where it is; a piece with a single point constraint and nothing else
translates rigidly (step 1 would leave its rotation and scale free); every
other piece touched by a constraint is solved.

All constraints on the solved pieces become real rows on the displacement d:

    Re(gamma_j^H d) = h_j                                   (the KKT rows of §4)

the point constraints first (an x row and a y row per vertex, in vertex
order), then the general rows in the order they were given.  `Layout` is the
structure (which rows), built once per constraint structure; `Targets` the
values (h and the point targets), built per solve.

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> from solver.edit.constraints import Constraints
>>> g = MotionGraph(two_rows())
>>> c = Constraints().with_point(0, "pin", g.pos[0]).with_point(1, "drag", g.pos[1] + 1)
>>> lay = Layout(g, c); t = Targets(g, lay, c)
>>> lay.K.tolist(), t.h.tolist()
([0, 1], [0.0, 0.0, 1.0, 0.0])
"""
from __future__ import annotations

import numpy as np


class Layout:
    """The rows of one constraint structure.

    K : (k,) sorted point-constrained vertices on solved pieces; cols : list of
    (vertices, coefficients gamma) per row; labels : how an error names each row;
    n_points = 2 k (the point rows come first); solve : (n_components,) bool;
    nfixed : (n_components,) point constraints per piece; translate : piece ->
    its one point-constrained vertex, for pieces that only translate.
    """

    def __init__(self, graph, constraints):
        g = graph
        comp = g.component
        points = constraints.points
        fixed_v = np.array(sorted(points), np.int64)
        nfixed = np.bincount(comp[fixed_v], minlength=g.n_components)
        has_gen = np.zeros(g.n_components, bool)
        for c in constraints.general:
            has_gen[comp[c.vertices]] = True
        translate = (nfixed == 1) & ~has_gen
        solve = ((nfixed > 0) | has_gen) & ~translate
        self.translate = {int(comp[v]): int(v) for v in fixed_v if translate[comp[v]]}
        self.solve, self.nfixed, self.fixed_v = solve, nfixed, fixed_v
        self.K = fixed_v[solve[comp[fixed_v]]] if len(fixed_v) else fixed_v
        cols, labels = [], []
        for v in self.K:
            cols += [(np.array([v]), np.array([1.0 + 0j])), (np.array([v]), np.array([1j]))]
            lab = f"{points[int(v)][0]} of individual {g.ids[g.vagent[v]]} at plane {g.vsample[v] + 1}"
            labels += [lab, lab]
        for c in constraints.general:
            for j in range(c.coeffs.shape[0]):
                cols.append((c.vertices, np.conj(c.coeffs[j])))
                labels.append(c.label)
        self.cols, self.labels = cols, labels
        self.n_points = 2 * len(self.K)

    @property
    def general_cols(self):
        return self.cols[self.n_points:]

    @property
    def general_labels(self):
        return self.labels[self.n_points:]


class Targets:
    """The values of one constraint set on its Layout: what a prepared solve reads.

    fixed : vertex -> target (complex, m), in the order the points were put;
    h : (rows,) float, the rows' right-hand sides on the displacement;
    dK : (k,) complex, the point targets minus the original, on Layout.K.
    move : a drag move, shown during the gesture and not kept (the editor sets
    it): a direct strategy may answer it by superposition (elimination.py).
    """
    move = False

    def __init__(self, graph, layout, constraints):
        g = graph
        self.fixed = constraints.targets()
        self.dK = np.array([self.fixed[int(v)] for v in layout.K], complex) - g.pos[layout.K]
        h = np.empty(2 * len(self.dK))
        h[0::2], h[1::2] = self.dK.real, self.dK.imag
        gen = [c.rhs - (c.coeffs @ g.pos[c.vertices]).real for c in constraints.general]
        self.h = np.concatenate([h, *gen]) if gen else h

    @property
    def h_general(self):
        return self.h[len(self.dK) * 2:]

    def prior_translation(self, graph, spring) -> np.ndarray:
        """(V,) complex: pieces held by springs stay near the translation of their
        first-put point constraint (zero where none)."""
        comp = graph.component
        tau = np.zeros(graph.V, complex)
        if spring.any() and self.fixed:
            fv = np.fromiter(self.fixed, np.int64, len(self.fixed))      # in the order put
            pieces = np.unique(comp[spring])
            fc = comp[fv]
            on = np.isin(fc, pieces)
            if on.any():
                # the first-put point constraint of each such piece
                uc, first = np.unique(fc[on], return_index=True)
                v = fv[on][first]
                t = np.array([self.fixed[int(u)] for u in v], complex) - graph.pos[v]
                shift = np.zeros(graph.n_components, complex)
                shift[uc] = t
                has = np.zeros(graph.n_components, bool)
                has[uc] = True
                m = has[comp]
                tau[m] = shift[comp[m]]
        return tau

    def finish(self, graph, layout, d):
        """Pieces outside the solve hold still, translated pieces move rigidly (in
        place; one pass over the vertices, whatever the number of pieces)."""
        tr = layout.translate
        if tr:
            comp = graph.component
            p = np.fromiter(tr.keys(), np.int64, len(tr))
            v = np.fromiter(tr.values(), np.int64, len(tr))
            shift = np.zeros(graph.n_components, complex)
            shift[p] = np.array([self.fixed[int(u)] for u in v], complex) - graph.pos[v]
            has = np.zeros(graph.n_components, bool)
            has[p] = True
            m = has[comp]
            d[m] = shift[comp[m]]
        return d
