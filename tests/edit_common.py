"""Shared graphs for the tests of solver/edit/ (not a test module)."""
from solver import MotionGraph
from solver.dev.synth import marching_group


def three_pieces():
    """Nine individuals in three groups: a graph of three connected pieces."""
    m = marching_group(9, 241, seed=4, spacing=1.5)
    return MotionGraph(m, groups=[0, 0, 0, 1, 1, 1, 2, 2, 2])


def constrained(g):
    """A constraint set touching each piece differently: piece of agent 0 held at two
    points and a line; agent 3's piece at one point only (it translates); agent
    6's piece untouched.  Returns the Constraints."""
    from solver.edit import Constraints
    from solver.edit import constraints as C
    c = Constraints()
    c = c.with_point(g.vertex(0, 0), "pin", g.pos[g.vertex(0, 0)])
    c = c.with_point(g.vertex(1, g.T - 1), "drag", g.pos[g.vertex(1, g.T - 1)] + (1.5 + 0.5j))
    c = c.with_point(g.vertex(3, 2), "drag", g.pos[g.vertex(3, 2)] + (0.5 - 1j))
    z = g.pos[g.vertex(2, 4)]
    return c.with_general(C.line(g, 2, 4, (z.real, z.imag + 0.3), (1.0, 0.2)))


def feasible_directions(g, c, lay, rng, n=6):
    """Random displacements that keep every constraint of `c` (zero on held
    vertices, along the line on the line's vertex) on the solved pieces only."""
    import numpy as np
    solved = lay.solve[g.component]
    out = []
    for _ in range(n):
        d = (rng.standard_normal(g.V) + 1j * rng.standard_normal(g.V)) * solved
        d[list(c.points)] = 0
        for ln in c.general:
            v = int(ln.vertices[0])
            along = 1j * np.conj(ln.coeffs[0, 0])          # the line's direction
            d[v] = along * (d[v] * np.conj(along)).real
        out.append(0.05 * d)
    return out


def check_strategy(module, tol):
    """The measured contract of a strategy's prepare/solve (used per strategy module)."""
    import threading

    import numpy as np

    from solver.edit import Problem
    g = three_pieces()
    c = constrained(g)
    p1 = Problem(g, scale_compensation=False)
    prep = module.prepare(p1, c)
    sol = prep.solve(prep.targets(c))
    d = sol.d
    # constraints hold; the untouched piece stays, the one-point piece translates
    for v, t in c.targets().items():
        assert abs(g.pos[v] + d[v] - t) < 1e-12
    ln = c.general[0]
    assert abs(float((ln.coeffs @ (g.pos + d)[ln.vertices]).real[0]) - ln.rhs[0]) < tol
    still = g.component == g.component[g.vertex(6, 0)]
    moved = g.component == g.component[g.vertex(3, 0)]
    assert np.all(d[still] == 0) and np.allclose(d[moved], 0.5 - 1j, atol=1e-12)
    # step 1 is the constrained minimum of E1 (Eq. 4): feasible moves cost energy
    e0 = p1.energy(d, 1)
    for delta in feasible_directions(g, c, prep.layout, np.random.default_rng(1)):
        assert p1.energy(d + delta, 1) >= e0 - tol * max(1.0, e0)
    # precompute/solve: new targets on the prepared structure = a fresh prepare
    p2 = Problem(g)
    prep2 = module.prepare(p2, c)
    moved_c = c.with_point(g.vertex(1, g.T - 1), "drag", g.pos[g.vertex(1, g.T - 1)] + (2.5 - 0.5j))
    a = prep2.solve(prep2.targets(moved_c)).d
    b = module.prepare(p2, moved_c).solve(module.prepare(p2, moved_c).targets(moved_c)).d
    assert np.max(np.abs(a - b)) < tol
    # a solve changes nothing in the Prepared: repeated and concurrent solves agree bitwise
    t = prep2.targets(moved_c)
    first = prep2.solve(t).d
    out = []
    jobs = [threading.Thread(target=lambda: out.append(prep2.solve(t).d)) for _ in range(3)]
    for j in jobs:
        j.start()
    for j in jobs:
        j.join()
    assert len(out) == 3 and all(np.array_equal(first, o) for o in out)
    return prep2, moved_c
