"""stviz solver: the numerics of group motion editing (Kwon et al. 2008), no drawing.

Public API
----------
read_motion(path, fps=None) -> Motion
write_csv(motion, path)
MotionGraph(motion, sample_every=...)
Editor(graph, ...): pin, drag, solve
StvizError: every bad-input error
"""
from .errors import StvizError
from .motion import Motion
from .graph import MotionGraph
from .editor import Editor

try:  # the readers live in io.py
    from .io import read_motion, write_csv
except ImportError:  # pragma: no cover - during bootstrap only
    pass

__all__ = ["StvizError", "Motion", "MotionGraph", "Editor", "read_motion", "write_csv"]
