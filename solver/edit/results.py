"""What a solve reports (`SolveStats`), and the background exact solve as data:
`ExactJob` (an immutable snapshot to run in any thread) and `ExactSolution`."""
from __future__ import annotations

from dataclasses import dataclass, fields

from .._threads import single_threaded_blas
from .constraints import Constraints
from .layout import Targets
from .prepared import Prepared, Solution


@dataclass(frozen=True)
class SolveStats:
    """How the last solve went.

    state : 'exact' or 'preview' (what `Editor.positions` holds; None before any
        solve); mode : the strategy, 'schur', 'eliminate' or 'iterative';
    refactored : the constraint structure was (re)prepared for this solve;
    assemble_s, factor_s, step1_s, step2_s : seconds building the energies,
        preparing, and solving each step;
    iterations : PCG iterations per step, residual : the largest relative
        residual (an exact iterative solve only, else None).

    Reads also as the mapping it replaces: ``stats["state"]``, ``stats.get(k)``
    (a field that is None counts as absent).

    >>> s = SolveStats(state="exact", mode="schur")
    >>> s["state"], s.get("residual", "none"), "mode" in s
    ('exact', 'none', True)
    """
    state: str | None = None
    mode: str | None = None
    refactored: bool | None = None
    assemble_s: float | None = None
    factor_s: float | None = None
    step1_s: float | None = None
    step2_s: float | None = None
    iterations: list | None = None
    residual: float | None = None

    def keys(self):
        return [f.name for f in fields(self) if getattr(self, f.name) is not None]

    def __getitem__(self, key):
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def __contains__(self, key):
        return key in self.keys()

    def get(self, key, default=None):
        return getattr(self, key) if key in self.keys() else default

    def items(self):
        return [(k, getattr(self, k)) for k in self.keys()]


@dataclass(frozen=True)
class ExactSolution:
    """The exact answer for one constraint set (`Editor.exact_solution`).

    constraints : the Constraints it solved (an immutable snapshot);
    prepared : the Prepared it used (its `problem` is the graph's energies);
    solution : d1, d (V,) complex, the Eq. 8 rotations and solve info.
    """
    constraints: Constraints
    prepared: Prepared
    solution: Solution

    @property
    def d(self):
        return self.solution.d

    @property
    def d1(self):
        return self.solution.d1

    @property
    def info(self) -> dict:
        return dict(self.solution.info)


@dataclass(frozen=True)
class ExactJob:
    """The exact solve of one constraint set, ready to run in any thread.

    constraints : the Constraints value; prepared : its Prepared; targets : its
    Targets; warm : (d1, d) of a preview of the same structure to start the
    iterative solve from, or None.  Nothing here changes when the caller's constraints do.
    """
    constraints: Constraints
    prepared: Prepared
    targets: Targets
    warm: tuple | None = None

    def run(self) -> ExactSolution:
        with single_threaded_blas():
            sol = self.prepared.solve(self.targets, warm=self.warm)
        return ExactSolution(self.constraints, self.prepared, sol)
