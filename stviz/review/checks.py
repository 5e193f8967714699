"""The review's judgement: each measured number (solver.metrics.scene_metrics)
with a one-line meaning, its unit, and -- for the rules a scene must keep --
the rule and whether it holds.  Comparisons only; the numbers come from
solver.metrics.

    >>> rules, info = judge(metrics, scene)
    >>> [r["label"] for r in rules if r["passed"] is False]
    ['speed jump ratio']
"""
from __future__ import annotations

from .fmt import sig

RESIDUAL_MAX = 1e-6          # m: pins and drags are hard constraints
SPEED_JUMP_MAX = 1.2         # x the source's (issue 13)

#: The rules, for the report's key: name -> (label, unit, meaning, rule).
RULES = {
    "constraints": (
        "constraint residual", "m",
        "the largest distance between a pinned or dragged vertex and its target after the solve",
        f"at most {sig(RESIDUAL_MAX)} m"),
    "clearance": (
        "new close pairs", "frames",
        "frames where two individuals are closer than the scene's threshold (metres between "
        "centres) and the source did not already have that pair that close (2 cm tolerance)",
        "0 frames"),
    "obstacles": (
        "frames inside an obstacle", "frames",
        "frames where someone's centre is inside an obstacle of the scene",
        "0 frames"),
    "walkable": (
        "nobody outside the walkable area", "frames",
        "frames where someone's centre is outside the scene's walkable area, or where a step "
        "between two frames crosses a wall (the area: [scene] walkable, or the source's own "
        "geometry); the note counts the frames with someone closer to a wall than the body "
        "radius (threshold / 2), which the postprocess keeps",
        "0 frames"),
    "postprocess": (
        "postprocess", "",
        "how each collision / time-warp pass ended: 'resolved' means no contact is left on the "
        "trajectories between the planes; 'stuck' that the contacts left all involve held "
        "vertices (pins, trajectory ends), which the close-pairs rule then judges",
        "every pass resolved or stuck on held vertices"),
    "smoothness": (
        "popping at the planes", "×",
        "the largest frame-to-frame change in any individual's speed at the graph planes, "
        "divided by the largest anywhere else in the edited motion: a velocity step where "
        "the edit's displacement is interpolated between planes shows as a spike; the speed "
        "jump against the source (below) is shown too",
        f"at most {sig(SPEED_JUMP_MAX)}, or a speed jump at most {sig(SPEED_JUMP_MAX)} × the source's"),
}

CLEARANCE_WHY = (
    "Why the source decides which close pairs count: real crowds hold couples and families "
    "who walk closer than any one threshold (UCY students: 25 frames with a pair below 0.3 m, "
    "down to 0.141 m, every one of them already in the tracked data). Judging those against "
    "the threshold would fail real scenes for what the people did, not for what the edit did; "
    "per-individual radii would need body sizes the data does not carry. So a pair below the "
    "threshold fails only if the edit brought it there, or brought it more than 2 cm closer "
    "than the source had it. Where the edit re-times the motion (a time warp), frames cannot be "
    "matched to the source and every pair below the threshold counts.")

ENERGY_WHY = (
    "E1 is the distortion energy of step 1 (Eq. 4): how much the spatial, temporal and "
    "spatiotemporal triangle features changed, free to translate, rotate and scale. Both "
    "numbers are that one energy, measured on two results: step 1's positions minimise it "
    "under the constraints, so any other result has more of it. Step 2 (scale compensation, "
    "Eqs. 8-10) minimises a different energy, E2, which also asks every triangle to keep its "
    "size; its result therefore has a higher E1 than step 1's. That is a different objective, "
    "not a regression (compare the scale errors, which step 2 usually lowers). Without scale "
    "compensation the two numbers are equal.")

#: Numbers shown without a rule: name -> (label, unit, meaning).
INFO = {
    "individuals": ("individuals", "", "people in the edited motion"),
    "frames": ("frames", "", "frames of the edited motion"),
    "duration": ("duration", "s", "length of the edited motion"),
    "planes": ("graph planes", "", "sampled frames of the constraint solve's graph (§3)"),
    "vertices": ("graph vertices", "", "one per individual per plane"),
    "groups": ("groups", "", "clips solved as separate groups (no formation edge between them)"),
    "n_constraints": ("constraints", "", "pins, drags and other constraints of the solve"),
    "energy_step1": ("E1 after step 1", "", "step 1's distortion energy (Eq. 4) at its own result"),
    "energy_final": ("E1 after step 2", "", "the same energy at the final result (see the key)"),
    "scale_error_step1": ("scale error after step 1", "%",
                          "mean |area′/area − 1| of the plane triangles after step 1 (Fig. 3b)"),
    "scale_error_final": ("scale error after step 2", "%",
                          "the same after scale compensation (Fig. 3c)"),
    "heading_gap_deg": ("heading gap", "°",
                        "at the last plane, how far the formation's turn differs from the turn "
                        "of its heading (Fig. 5: small with the spatiotemporal term)"),
    "speed_ratio_mean": ("mean speed ratio", "×",
                         "edited ÷ source path speed per individual, averaged"),
    "speed_ratio_max": ("largest speed ratio", "×", "the same, the individual sped up most"),
    "speed_jump_original": ("speed jump, source", "m/s",
                            "largest frame-to-frame change in any individual's speed in the source"),
    "speed_jump_edited": ("speed jump, edited", "m/s", "the same in the edited motion"),
    "closest": ("closest pair", "m", "smallest distance between two centres in any frame"),
    "closest_source": ("closest pair, source", "m", "the same in the source"),
    "below_threshold": ("frames with a pair below the threshold", "frames",
                        "all of them, including pairs the source already had that close"),
    "passes": ("collision passes", "", "passes of the §6.1 iteration (each resolves every "
                                       "contact found at once)"),
    "speed_dev_before": ("speed deviation before", "m/s",
                         "mean RMS difference from the source's speeds before the time warp"),
    "speed_dev_after": ("speed deviation after", "m/s", "the same after it (Fig. 10c)"),
    "seconds": ("run time", "s", "replaying the scene (solve and postprocess)"),
    "reached_individuals": ("individuals the edit moved", "",
                            "individuals with a vertex moved by more than 1 µm by the constraint solve"),
    "reached_seconds": ("reach in time", "s", "the farthest moved vertex from the nearest "
                        "constrained plane (a reach bounds it: [scene] reach)"),
    "reached_metres": ("reach in space", "m", "the farthest moved vertex from the nearest "
                       "constrained individual at its own plane"),
}


def _n(n, one, many):
    return f"{n} {one if n == 1 else many}"


def _rule(name, value, passed, note="", unit=None):
    label, u, meaning, rule = RULES[name]
    return {"name": name, "label": label, "value": value, "unit": u if unit is None else unit,
            "meaning": meaning, "rule": rule, "passed": passed, "note": note}


def judge(m: dict, scene) -> tuple[list, list]:
    """(rules, info) of one scene's metrics: rules are dicts with name, label,
    value, unit, meaning, rule, passed (bool) and note; info the same without
    rule / passed."""
    rules = []
    st = m.get("stages") or []
    if st:
        r = max(s["constraint_residual"] for s in st)
        rules.append(_rule("constraints", r, r <= RESIDUAL_MAX))
    c = m["clearance"]
    thr = c["threshold"]
    src = c.get("source")
    if src is not None:
        note = ""
        if src["frames"] and not src["new_frames"]:
            n, k = src["frames"], src["pairs"]
            closer = (f"the edit brought none more than {sig(100 * src['most_closer'])} cm closer"
                      if src["most_closer"] > 0 else "the edit brought none closer")
            note = (f"{_n(n, 'frame has', 'frames have')} a pair below {sig(thr)} m (closest "
                    f"{sig(src['closest'])} m); {'that pair was' if k == 1 else f'all {k} such pairs were'} "
                    f"already that close in the source, and {closer}.")
        elif src["new_frames"]:
            note = (f"{_n(src['new_pairs'], 'pair', 'pairs')} on {_n(src['new_frames'], 'frame', 'frames')} "
                    f"came below {sig(thr)} m through the edit (closest {sig(src['closest_new'])} m).")
        rules.append(_rule("clearance", src["new_frames"], src["new_frames"] == 0, note))
    else:
        n = c["collision_frames"]
        rules.append(_rule("clearance", n, n == 0,
                           "Re-timed: frames cannot be matched to the source, so every pair below "
                           "the threshold counts" + (f" (closest {sig(c['min_pair_distance'])} m)." if n else ".")))
    if [o for o in scene.obstacles if o is not getattr(scene, "walkable", None)]:
        n = c["penetration_frames"]
        d = c["max_obstacle_depth"]
        rules.append(_rule("obstacles", n, n == 0,
                           f"Deepest {sig(d)} m inside." if n and d is not None else ""))
    w = m.get("walkable")
    if w is not None:
        n = w["outside_frames"]
        note = (f"Deepest {sig(w['deepest_outside'])} m outside, first at frame {w['first_outside']}. "
                if n else "")
        note += (f"{_n(w['near_frames'], 'frame has', 'frames have')} someone closer than the body "
                 f"radius {sig(w['radius'])} m to a wall (the source: {w['source_near_frames']}; "
                 f"{w['source_outside_frames']} outside).")
        rules.append(_rule("walkable", n, n == 0, note))
    if m["postprocess"]:
        bad = [p for p in m["postprocess"] if p["reason"] not in ("resolved", "stuck")]
        text = "; ".join(f"{p['op']}: re-timed (Eq. 12)" if p["op"] == "timewarp" and p["reason"] == "resolved"
                         else f"{p['op']}: {p['reason']} after {_n(p['passes'], 'pass', 'passes')}"
                         for p in m["postprocess"])
        rules.append(_rule("postprocess", text, not bad))
    sm = m["smoothness"]
    at = (f", largest for individual {sm['at_individual']} at {sig(sm['at_time'])} s"
          if sm.get("at_time") is not None else "")
    ok = sm["plane_ratio"] <= SPEED_JUMP_MAX or sm["ratio"] <= SPEED_JUMP_MAX
    note = (f"Judged on the {sm['motion']}: the largest speed change is {sig(sm['speed_jump_edited'])} "
            f"m/s per frame{at}, {sig(sm['ratio'])} × the source's {sig(sm['speed_jump_original'])}")
    if sm["ratio"] > SPEED_JUMP_MAX and ok:
        note += ("; it comes from the speeds the edit itself changes between the planes (a "
                 "time warp would restore them, Fig. 10), not from a step at a plane")
    rules.append(_rule("smoothness", sm["plane_ratio"], ok, note + "."))
    return rules, _info(m)


def _info(m: dict) -> list:
    """The info rows of one scene's metrics (judge's second list)."""
    st, sm, c = m.get("stages") or [], m["smoothness"], m["clearance"]
    info = []

    def add(name, value):
        label, unit, meaning = INFO[name]
        info.append({"name": name, "label": label, "value": value, "unit": unit, "meaning": meaning})

    add("individuals", m["individuals"])
    add("frames", m["frames"])
    add("duration", (m["frames"] - 1) / m["fps"])
    for s in st:
        add("planes", s["samples"])
        add("vertices", s["vertices"])
        add("groups", s["groups"])
        add("n_constraints", s["constraints"])
        add("energy_step1", s["energy_step1"])
        add("energy_final", s["energy_final"])
        add("scale_error_step1", 100 * s["scale_error_step1"])
        add("scale_error_final", 100 * s["scale_error_final"])
        add("heading_gap_deg", s["heading_gap_deg"])
        if "reach" in s:
            add("reached_individuals", s["reach"]["individuals"])
            add("reached_seconds", s["reach"]["seconds"])
            add("reached_metres", s["reach"]["metres"])
    sr = m["speed_ratio"]
    if sr["individuals"]:
        add("speed_ratio_mean", sr["mean"])
        add("speed_ratio_max", sr["max"])
    add("speed_jump_original", sm["speed_jump_original"])
    add("speed_jump_edited", sm["speed_jump_edited"])
    add("closest", c["min_pair_distance"])
    add("closest_source", c["source_min_pair_distance"])
    add("below_threshold", c["collision_frames"])
    for p in m["postprocess"]:
        add("passes", p["passes"])
        if p["op"] in ("timewarp", "postprocess"):
            add("speed_dev_before", p["speed_deviation_before"])
            add("speed_dev_after", p["speed_deviation_after"])
    return info
