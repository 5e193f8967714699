"""What a solve reports: `SolveStats`, and `ExactSolution` (a background result)."""
from __future__ import annotations

from dataclasses import dataclass, fields

from .constraints import Constraints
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
