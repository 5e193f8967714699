"""Paper §6.1: collision avoidance between individuals and with obstacles.

Each trajectory is the time-parameterized piecewise-linear curve through its
vertices: on the interval between planes i and i+1 an individual is at
``p(s) = (1 - s) z[v_i] + s z[v_{i+1}]``, s in [0, 1], for everyone at the same
s (planes are shared times, so any common time warp of §6.2 leaves the
closest approaches unchanged).

Detection (per pass, vectorized)
    Candidate pairs come from a cKDTree on the segments' midpoints, one
    layer per interval (no all-pairs test): two segments can come closer
    than the threshold only if their midpoints are closer than threshold +
    both half-lengths.  For a candidate pair the relative position is
    r(s) = r0 + s (r1 - r0), so the moment of closest approach is
    s* = clip(-Re(conj(r0) (r1 - r0)) / |r1 - r0|^2, 0, 1) and the closest
    points are p_a(s*), p_b(s*) -- exactly, no sampling.  Each pair gets one
    contact per interval where it is closer than the threshold (a contact at
    a shared vertex, s* = 1 on one interval and 0 on the next, is kept once).
    Obstacle contacts: the deepest point of every segment inside an obstacle
    (obstacles.py, analytic).

Response (one pass = one constrained solve, all contacts together)
    A pair contact becomes one linear row on the positions (§6.1: the point is
    a combination of two temporally adjacent vertices):

        Re( conj(n) [ (1-s) a_i + s a_{i+1} - (1-s) b_i - s b_{i+1} ] ) >= d + 0.1 threshold

    with n the unit direction from b's closest point to a's and d their
    distance: the pair is pulled apart by 10 % of the threshold along n (the
    target is capped at 1.02 threshold, so a pair just short of it is not
    over-pushed).  An obstacle contact pulls the deepest point p to the
    nearest boundary point q (outward normal n), plus a 1 mm push margin:

        Re( conj(n) [ (1-s) v_i + s v_{i+1} ] ) >= Re(conj(n) q) + margin.

    Guard rows: pairs already within 1.1 threshold, and points within
    0.1 threshold outside an obstacle, get the same rows with the target
    "stay at least at the threshold / outside"; they are inactive unless the
    pass would push them in, which keeps one pass from creating the next
    pass's collisions (Fig. 8 needs 7 passes with them, 31 without; Fig. 9 13 and 147).

    Energy: Eq. 6's temporal features E_T on the subgraph of the trajectories
    the contacts touch (their vertices and motion edges only), with local
    coordinates (Eq. 1) taken from the current positions, so a pass without
    contacts moves nothing and each pass minimally distorts the trajectories
    as they are; plus a weak spring  EPS * diag(H) |d|^2  (EPS = 1e-2) to the
    current positions.  The spring is a documented addition: E_T alone is a
    second difference along each chain, under which long stretches of a
    trajectory slide almost for free, and a pass then moved people by tens of
    metres to satisfy a 6 cm push; the spring keeps pushes local and makes
    every chain determined.  Each trajectory's first and last vertex is held
    (the first and last frames of the clip, for individuals present
    throughout), and so is every vertex the caller holds (the editor's pins).

    In real unknowns x = (Re d, Im d) of the free displacements the pass is the
    inequality-constrained least-squares problem (the KKT system of §4.2 with
    one-sided rows)

        min x^T H x   s.t.   C x >= h,        H = real form of A^H A + spring,

    H block diagonal (one banded block per chain, bandwidth 5), so rows that
    share no trajectory are independent and each cluster of linked rows is
    solved on its own chains by a banded Cholesky.  It is solved exactly
    through its dual: with S = C H^-1 C^T (the Schur complement) the multipliers
    solve  min mu^T S mu / 2 - h^T mu,  0 <= mu <= cap,  a non-negative
    least-squares problem (see `_dual_qp`), and x = H^-1 C^T mu.  Every row
    holds after the pass (to ~1e-9 m) unless it is capped: a push is bounded
    (cap) and a row whose free vertices have small weights (right next to a
    held vertex) asks for at most max_move of them per pass, so a pass whose
    rows cannot all hold (a person between a wall and a neighbour) stays
    bounded; the rest is picked up by the next pass.  At most max_rows rows
    (worst first) enter one pass, which bounds a pass's time.

Passes repeat until no contact is left.  They stop early, never loop forever,
at ``max_iterations`` passes, ``max_seconds`` (checked between passes), when
nothing can move (every remaining contact touches only held vertices:
"stuck") or when the total violation has not improved for ``patience``
passes ("stalled").  The result then lists exactly which pairs and
penetrations remain, with their times; it holds the best state met.
"""
from .contacts import Contact, Trajectories, default_held, find_contacts
from .driver import CollisionResult, avoid_collisions

__all__ = ["Contact", "CollisionResult", "Trajectories", "avoid_collisions", "default_held",
           "find_contacts"]
