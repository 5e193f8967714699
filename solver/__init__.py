"""stviz solver: the numerics of group motion editing (Kwon et al. 2008), no drawing.

Public API (the same list as ``__all__`` and the README):

Data and files
    Motion               (F, N, 2) positions of N individuals over F frames, ids, fps
    read_motion          a trajectory file -> Motion (CSV, ETH/UCY; through PedPy: JuPedSim,
                         Vadere, Viswalk, Pathfinder, crowd:it, PDA HDF5, PedPy text)
    write_motion         Motion -> a file, the format by its suffix (.csv .txt .sqlite .usd)
    write_csv            Motion -> CSV frame,agent,x,y
§3 graph and §4 editing
    MotionGraph          vertices per individual per plane, formation and motion edges
    Editor               pins, drags, linear constraints; the two-step solve
§3 clips and §5 stitching
    Clip, Timeline       clips placed on a shared timeline
    split_time, split_group, merge, stitch, apply_op     composition operations
§6 postprocess
    avoid_collisions, time_warp, resample, postprocess, Circle, ConvexPolygon, WalkableArea
Scenes (the scripted entry points)
    Scene, load_scene, save_scene    a scene file: sources, composition, constraints, postprocess
    run_scene                        replay a scene -> SceneResult
    scene_metrics                    the measured numbers of a replay
Errors
    StvizError (bad input), InternalError (a bug of ours), Cancelled (a run stopped on request)

>>> import solver
>>> sorted(solver.__all__) == sorted(set(solver.__all__)) and all(hasattr(solver, n) for n in solver.__all__)
True
"""
from .errors import Cancelled, InternalError, StvizError

# The names load on first use (PEP 562), so `import solver.errors` or a
# command's --help does not pay for scipy and the whole solver.
_HOME = {
    "Motion": "motion", "MotionGraph": "graph", "Editor": "editor",
    "read_motion": "io", "write_csv": "io", "write_motion": "io",
    "Clip": "clip", "Timeline": "compose", "apply_op": "compose", "merge": "compose",
    "split_group": "compose", "split_time": "compose", "stitch": "compose",
    "Circle": "post.obstacles", "ConvexPolygon": "post.obstacles", "WalkableArea": "post.walls",
    "avoid_collisions": "post.collisions", "time_warp": "post.timewarp",
    "resample": "post.resample", "postprocess": "post.postprocess",
    "Scene": "scene.schema", "load_scene": "scene.document", "save_scene": "scene.document",
    "run_scene": "scene.replay", "scene_metrics": "scene.measures",
}


def __getattr__(name):
    if name in _HOME:
        import importlib
        value = getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'solver' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_HOME))


__all__ = ["Motion", "read_motion", "write_motion", "write_csv",
           "MotionGraph", "Editor",
           "Clip", "Timeline", "split_time", "split_group", "merge", "stitch", "apply_op",
           "avoid_collisions", "time_warp", "resample", "postprocess", "Circle", "ConvexPolygon",
           "WalkableArea",
           "Scene", "load_scene", "save_scene", "run_scene", "scene_metrics",
           "StvizError", "InternalError", "Cancelled"]
