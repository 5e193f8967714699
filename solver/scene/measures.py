"""The measured numbers of one scene run (solver.scene.replay.SceneResult),
for the review: distortion, scale, heading, smoothness, clearance and what
each postprocess entry did.  Deterministic; timings are kept apart."""
from __future__ import annotations

import numpy as np

from ..metrics import (close_pairs, heading_gap_deg, plane_step_ratio, same_frames,
                       speed_jump, speed_jump_at, speed_ratio, triangle_scale_error)
from ..edit.reach import extent
from ..motion import Motion
from ..post.postprocess import check_frames


def retimes(scene) -> bool:
    """The scene's postprocess re-times the motion (a time warp)."""
    return any(op["op"] == "timewarp" or (op["op"] == "postprocess" and op.get("timewarp", True))
               for op in scene.post)


def judged_motion(result) -> tuple[Motion, str]:
    """The edited motion whose smoothness is judged, and which one it is: the
    constraint solve's (the §4 edit carried to every frame), or the final
    motion where the postprocess re-times it (the time warp restores the
    speeds the edit changed: Fig. 10) or where there are no constraints (the
    postprocess is the edit)."""
    if result.stage.layer and not retimes(result.scene):
        return result.stage.motion(), "constraint solve's motion"
    return result.motion, "final motion (after the postprocess)"


def scene_metrics(result) -> dict:
    """Numbers of one scene run (deterministic; timings are kept apart)."""
    scene = result.scene
    final = result.motion
    out = {"individuals": final.n_individuals, "frames": final.n_frames, "fps": final.fps}
    stages = []
    for st in result.stages:
        ed, g = st.editor, st.graph
        z1 = g.pos + ed.d1
        stages.append({
            "groups": len(set(map(str, g.group))), "vertices": g.V, "samples": g.T,
            "constraints": len(ed.fixed) + len(ed.general),
            "energy_step1": ed.energy(z1), "energy_final": ed.energy(),
            "scale_error_step1": triangle_scale_error(g, z1),
            "scale_error_final": triangle_scale_error(g, ed.positions),
            "heading_gap_deg": heading_gap_deg(g, ed.positions),
            "constraint_residual": ed.constraint_residual(),
            "reach": extent(g, ed.constraints, ed.d)})        # how far the edit reached (issue 20)
    out["stages"] = stages
    if stages:
        out["distortion"] = {"before": 0.0, "after_step1": sum(s["energy_step1"] for s in stages),
                             "after": sum(s["energy_final"] for s in stages)}
    source = result.composed.motion()
    out["speed_ratio"] = speed_ratio(source, final)
    judged, which = judged_motion(result)
    s0 = speed_jump(source)
    s1, who, row = speed_jump_at(judged)
    if judged is not final:
        rows = result.stage.graph.sample_frames
    elif result.post and result.post[-1]["graph"].motion.n_frames == final.n_frames:
        rows = result.post[-1]["graph"].sample_frames
    else:
        rows = ()
    out["smoothness"] = {"motion": which, "speed_jump_original": s0, "speed_jump_edited": s1,
                         "ratio": s1 / s0 if s0 > 0 else (1.0 if s1 == 0 else float("inf")),
                         "plane_ratio": plane_step_ratio(judged, rows),
                         "at_individual": who, "at_time": None if row is None else row / judged.fps}
    from ..post.walls import WalkableArea
    others = [o for o in scene.obstacles if not isinstance(o, WalkableArea)]
    fc = check_frames(final, scene.threshold, others)
    out["clearance"] = {"threshold": scene.threshold, "min_pair_distance": fc["closest"],
                        "max_obstacle_depth": fc["deepest"] if np.isfinite(fc["deepest"]) else None,
                        "collision_frames": fc["pair_frames"], "penetration_frames": fc["inside_frames"]}
    if same_frames(source, final):
        out["clearance"]["source"] = close_pairs(source, final, scene.threshold)
    if scene.walkable is not None:
        out["walkable"] = walkable_measures(scene, source, final)
    so = check_frames(source, scene.threshold, others)
    out["clearance"]["source_collision_frames"] = so["pair_frames"]
    out["clearance"]["source_min_pair_distance"] = so["closest"]
    post = []
    for p in result.post:
        pr = p["result"]
        post.append({"op": p["op"], "reason": pr.collisions.reason, "passes": pr.collisions.iterations,
                     "remaining_collisions": len(pr.collisions.remaining_pairs),
                     "remaining_penetrations": len(pr.collisions.remaining_penetrations),
                     "speed_deviation_before": float(np.nanmean(pr.speed_deviation["before"])),
                     "speed_deviation_after": float(np.nanmean(pr.speed_deviation["after"]))})
    out["postprocess"] = post
    return out


def walkable_measures(scene, source, final) -> dict:
    """The walkable area measured on the final motion and the source: frames where
    someone is outside it (a centre outside, or a step between two frames across
    a wall) and frames where someone is closer than the body radius
    (threshold / 2) to a wall, with the deepest outside (m, None when nobody is)."""
    from ..post.obstacles import INSIDE_TOL
    from ..post.postprocess import frame_depths
    area = scene.walkable
    r = scene.threshold / 2
    out = {"radius": r, "source": area.source, "area_m2": float(area.geometry.area)}
    for key, m in (("", final), ("source_", source)):
        d = frame_depths(m, [area.with_radius(0.0)], near=0.5, segments=True)   # > 0: outside (runs)
        bad = np.nonzero(d > INSIDE_TOL)[0]
        out[key + "outside_frames"] = len(bad)
        out[key + "near_frames"] = int((d + r > INSIDE_TOL).sum())
        out[key + "deepest_outside"] = float(d[bad].max()) if len(bad) else None
        out[key + "first_outside"] = int(m.frame0 + bad[0]) if len(bad) else None
    return out
