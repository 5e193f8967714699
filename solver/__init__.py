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

from .io import read_motion, write_csv
from .compose import Clip, Timeline, apply_op, merge, replay, split_group, split_time, stitch
from .obstacles import Circle, ConvexPolygon
from .collisions import avoid_collisions
from .timewarp import time_warp
from .resample import resample
from .postprocess import postprocess

__all__ = ["StvizError", "Motion", "MotionGraph", "Editor", "read_motion", "write_csv",
           "Clip", "Timeline", "apply_op", "replay", "split_time", "split_group", "merge", "stitch",
           "Circle", "ConvexPolygon", "avoid_collisions", "time_warp", "resample", "postprocess"]
