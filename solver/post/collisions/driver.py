"""§6.1 driver: detect, solve a pass, repeat until no contact is left or a limit
is met; the result types."""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..._threads import single_threaded_blas
from ...errors import StvizError
from ...graph import MotionGraph
from ..obstacles import INSIDE_TOL, as_obstacles
from ..walls import WalkableArea, bind, check_passable, held_outside, walkable_of
from .contacts import (PUSH_MARGIN, Trajectories, _violation, contacts_list, default_held,
                       find_contacts)
from .passes import _solve_pass

MAX_ROWS = 400      # rows of one pass at most (worst first), bounds a pass's time


@dataclass
class CollisionResult:
    """What a collision-avoidance run did.

    positions  : (V,) complex vertex positions: after the last pass if it
                 converged, else the best state met (fewest contacts, then the
                 least total violation).
    converged  : no contact remains.
    reason     : 'resolved', 'max_iterations', 'max_seconds', 'stuck', 'stalled'
                 or 'cancelled'.
    iterations : passes (constrained solves) run.
    seconds    : wall time.
    remaining  : list[Contact] still violated at `positions`.
    history    : one dict per detection: pairs, penetrations, violation (m, the
                 summed shortfall), and for a pass rows, unknowns, qp_rounds.
    timings    : seconds in detection and in the solves.
    """
    positions: np.ndarray
    converged: bool
    reason: str
    iterations: int
    seconds: float
    remaining: list
    threshold: float
    history: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)

    @property
    def remaining_pairs(self) -> list:
        return [c for c in self.remaining if c.kind == "pair"]

    @property
    def remaining_penetrations(self) -> list:
        return [c for c in self.remaining if c.kind == "obstacle"]

    def report(self, limit: int = 20) -> str:
        """Readable summary: why it stopped, then the remaining contacts."""
        head = (f"collision avoidance: {self.reason} after {self.iterations} passes in "
                f"{self.seconds:.3f} s; {len(self.remaining_pairs)} pair contacts and "
                f"{len(self.remaining_penetrations)} obstacle penetrations remain "
                f"(threshold {self.threshold:g} m)")
        if self.remaining_pairs:
            head += f"; closest pair {min(c.distance for c in self.remaining_pairs):.3f} m"
        if self.remaining:
            frames = sorted({int(round(c.frame)) for c in self.remaining})
            head += (f", input frames {frames[0]}..{frames[-1]}" if len(frames) > 1
                     else f", input frame {frames[0]}")
        if not self.converged and self.reason in _REASONS:
            head += f"\n  ({_REASONS[self.reason]})"
        lines = [head] + [f"  {c}" for c in self.remaining[:limit]]
        if len(self.remaining) > limit:
            lines.append(f"  ... and {len(self.remaining) - limit} more")
        return "\n".join(lines)


_REASONS = {
    "stuck": "every remaining contact involves only held vertices (a trajectory's first or "
             "last vertex, or a pin): the threshold cannot be met there",
    "stalled": "the remaining violation stopped shrinking: the threshold is probably larger "
               "than the space allows",
    "max_iterations": "the pass limit max_iterations was reached",
    "max_seconds": "the time limit max_seconds was reached",
    "cancelled": "cancelled by the progress callback",
}



def avoid_collisions(graph: MotionGraph, positions=None, threshold: float = 0.5, obstacles=(),
                     held=None, hold: str = "trajectory", max_iterations: int = 5000,
                     max_seconds: float = 60.0, patience: int = 200, margin: float = PUSH_MARGIN,
                     max_move: float | None = None, max_rows: int = MAX_ROWS,
                     clearance: float = 0.0, progress=None) -> CollisionResult:
    """§6.1: iterate constrained passes until every pair keeps `threshold` metres at
    every time and no trajectory point is inside an obstacle.

    graph      : MotionGraph (gives trajectories, times and ids).
    positions  : (V,) complex or (T, N, 2) edited positions (default graph.pos).
    threshold  : metres; 0 disables the pair test (obstacles only).
    obstacles  : Obstacle objects or dicts (obstacles.obstacle_from_dict).
    held       : extra vertex indices kept fixed, e.g. ``list(editor.fixed)``;
                 see `default_held` for `hold`.
    clearance  : metres every trajectory point keeps from the obstacles (0: only
                 outside them).
    max_iterations, max_seconds, patience : when to give up (module docstring);
                 patience 0 never declares a stall.
    max_move, max_rows : per-pass bounds (module docstring); max_move defaults
                 to the threshold.
    margin     : metres beyond the boundary a pulled point is put.
    progress   : callable(stage, iteration, info) called after each detection
                 with stage 'collisions' and info {pairs, penetrations,
                 violation, seconds}; returning False cancels.

    A held vertex inside an obstacle cannot be moved out: StvizError naming the
    individual, plane and obstacle.  Returns a CollisionResult (the best state met,
    by remaining count and then total violation, if the run stops early).

    >>> from solver import Editor, MotionGraph
    >>> from solver.dev.synth import two_rows
    >>> g = MotionGraph(two_rows())                 # two rows, 1 m between neighbours
    >>> ed = Editor(g); ed.pin(0, 0); ed.pin(1, 0); ed.drag(0, g.T - 1, (4.0, -0.9)); _ = ed.solve()
    >>> res = avoid_collisions(g, ed.positions, threshold=0.8, held=list(ed.fixed))
    >>> res.converged, len(res.remaining)      # the formation kept its spacing: no pass needed
    (True, 0)
    """
    t_start = _time.perf_counter()
    g = graph
    if not isinstance(g, MotionGraph):
        raise StvizError(f"avoid_collisions needs a MotionGraph, got {type(g).__name__}")
    if not (np.isfinite(threshold) and threshold >= 0):
        raise StvizError(f"threshold must be >= 0 metres, got {threshold}")
    if int(max_rows) != max_rows or max_rows < 1:
        raise StvizError(f"max_rows must be an integer >= 1, got {max_rows}")
    for name, val in (("max_iterations", max_iterations), ("patience", patience)):
        if int(val) != val or val < 0:
            raise StvizError(f"{name} must be an integer >= 0, got {val}")
    if not (max_seconds > 0):
        raise StvizError(f"max_seconds must be > 0, got {max_seconds}")
    if not (np.isfinite(clearance) and clearance >= 0):
        raise StvizError(f"clearance must be >= 0 metres, got {clearance}")
    if max_move is None:
        max_move = threshold if threshold > 0 else 1.0
    if not (np.isfinite(max_move) and max_move > 0):
        raise StvizError(f"max_move must be > 0 metres, got {max_move}")
    z = g.vertex_positions(positions)
    obstacles = bind(as_obstacles(obstacles), threshold)
    held_mask = default_held(g, hold, () if held is None else held)
    area = walkable_of(obstacles)
    if area is not None:
        # a trajectory's own first/last vertex (not a pin or drag) that the edit put
        # outside the walkable area, or too near a wall, is freed: the passes bring it in
        ends = default_held(g, hold, ())
        if held is not None and len(held):
            ends[np.asarray(list(held), dtype=np.int64)] = False
        e = np.nonzero(ends)[0]
        held_mask[e[area.depth(z[e]) + clearance > INSIDE_TOL]] = False
    for ob in obstacles:
        hv = np.nonzero(held_mask)[0]
        if not len(hv):
            break
        depth = ob.depth(z[hv]) + (clearance if isinstance(ob, WalkableArea) else 0.0)
        inside = hv[depth > INSIDE_TOL]
        if len(inside):
            v = int(inside[0])
            who = (f"individual {g.ids[g.vagent[v]]} at plane {g.vsample[v] + 1} (frame "
                   f"{g.sample_frames[g.vsample[v]] + g.motion.frame0}) is held (pinned, or a "
                   f"trajectory's first/last vertex)")
            if isinstance(ob, WalkableArea):
                raise StvizError(f"{who} but {held_outside(ob, z[v], clearance)}")
            raise StvizError(f"{who} but lies inside obstacle {ob.name!r}")
    if area is not None:
        check_passable(g, z, held_mask, area, clearance)
    with single_threaded_blas():
        return _iterate(g, z, threshold, obstacles, held_mask, max_iterations, max_seconds,
                        patience, margin, max_move, max_rows, clearance, progress, t_start)


def _iterate(g, z, threshold, obstacles, held_mask, max_iterations, max_seconds, patience,
             margin, max_move, max_rows, clearance, progress, t_start):
    tr = Trajectories(g)
    history, t_detect, t_solve = [], 0.0, 0.0
    best = None
    last_gain = 0
    reason = "max_iterations"
    it = 0
    while True:
        t0 = _time.perf_counter()
        found = find_contacts(tr, z, threshold, obstacles, margin=margin, clearance=clearance)
        t_detect += _time.perf_counter() - t0
        viol = _violation(found, threshold)
        m = found.n_contacts
        history.append({"pairs": found.n_pairs, "penetrations": found.n_obstacle, "violation": viol})
        score = (m, viol)
        if best is None or score < best[0]:
            if best is None or viol < best[0][1] * (1 - 1e-3) or m < best[0][0]:
                last_gain = it
            best = (score, z.copy(), found.contacts())
        if progress is not None:
            info = {"pairs": found.n_pairs, "penetrations": found.n_obstacle, "violation": viol,
                    "seconds": _time.perf_counter() - t_start}
            if progress("collisions", it, info) is False:
                reason = "cancelled"
                break
        if m == 0:
            reason = "resolved"
            break
        if it >= max_iterations:
            reason = "max_iterations"
            break
        if _time.perf_counter() - t_start >= max_seconds:
            reason = "max_seconds"
            break
        if it - last_gain >= patience > 0:
            reason = "stalled"
            break
        t0 = _time.perf_counter()
        d, movable, info = _solve_pass(tr, z, held_mask, found, max_move, max_rows)
        t_solve += _time.perf_counter() - t0
        history[-1].update(info)
        if not (movable & ~found.guard).any():
            reason = "stuck"
            break
        z = z + d
        it += 1
    _, z_best, found_best = best
    remaining = contacts_list(g, found_best, obstacles)
    return CollisionResult(z_best, not remaining, reason, it, _time.perf_counter() - t_start,
                           remaining, float(threshold), history,
                           {"detect_s": t_detect, "solve_s": t_solve})

