"""stviz solver: the numerics of group motion editing (Kwon et al. 2008), no drawing.

Public API
----------
read_motion(path, fps=None, format=None) -> Motion   (CSV, ETH/UCY, and through PedPy: JuPedSim,
    Vadere, Viswalk, Pathfinder, crowd:it, PDA HDF5, PedPy text)
write_motion(motion, path, obstacles=(), progress=None)   (by suffix: .csv .txt .sqlite .usd/.usda/.usdc)
write_csv(motion, path)
MotionGraph(motion, sample_every=...)
Editor(graph, ...): pin, drag, solve
StvizError: every bad-input error
"""
from .errors import StvizError
from .motion import Motion
from .graph import MotionGraph
from .editor import Editor

from .io import read_motion, write_csv, write_motion
from .compose import Clip, Timeline, apply_op, merge, replay, split_group, split_time, stitch
from .obstacles import Circle, ConvexPolygon
from .collisions import avoid_collisions
from .timewarp import time_warp
from .resample import resample
from .postprocess import postprocess

__all__ = ["StvizError", "Motion", "MotionGraph", "Editor", "read_motion", "write_csv", "write_motion",
           "Clip", "Timeline", "apply_op", "replay", "split_time", "split_group", "merge", "stitch",
           "Circle", "ConvexPolygon", "avoid_collisions", "time_warp", "resample", "postprocess"]
