"""Where the bundled scenes live (the repository's scenes/ folder)."""
from __future__ import annotations

from pathlib import Path

from solver.errors import StvizError

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def bundled(name: str) -> Path:
    p = SCENES / name
    if not p.exists():
        raise StvizError(f"bundled scene file {p} is missing (install from a checkout: pip install -e .)")
    return p
