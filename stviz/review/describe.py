"""What a scene is, in words: where it comes from, what its compose, constraint
and post entries do,
and the paper's claim it reproduces.  Generated from the scene's three layers
(solver.scene.schema: [[compose]], [[constraints]], [[post]]), so the words cannot
drift from what runs:

    >>> changes_in_words(scene, result)
    'Pins 4 individuals (1, 5, 16, 20) at 0 s, drags 2 (15, 11) by (0, 5) m at 14 s and
     2 (30, 26) by (0, -5) m at 14 s, then removes collisions at 0.45 m ...'
"""
from __future__ import annotations

from pathlib import Path

from .fmt import pair, sig

DEFAULT_SOLVER = {"alpha": 1.0, "beta": 1.0, "scale_compensation": True}


def leading_comment(path) -> str:
    """The comment block at the top of a TOML file, as paragraphs ('' if none)."""
    try:
        lines = Path(path).read_text("utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return ""
    out = []
    for ln in lines:
        s = ln.strip()
        if not s.startswith("#"):
            break
        out.append(s.lstrip("#").strip())
    paras, cur = [], []
    for s in out + [""]:
        if s:
            cur.append(s)
        elif cur:
            paras.append(" ".join(cur))
            cur = []
    return "\n\n".join(paras)


def what_it_is(scene) -> str:
    """[scene] description, else the file's leading comment, else ''."""
    return scene.description or (leading_comment(scene.path) if scene.path else "")


def sources(scene) -> list[dict]:
    """One entry per clip: name, source file (absolute), individuals, frames, fps."""
    out = []
    base = scene.path.parent if scene.path else Path(".")
    for spec, clip in zip(scene.clip_specs, scene.clips):
        src = Path(str(spec["source"]))
        m = clip.motion
        out.append({"name": clip.name, "source": (src if src.is_absolute() else base / src).resolve(),
                    "individuals": m.n_agents, "frames": m.n_frames, "fps": m.fps})
    return out


def _who(n, ids, agent, clip):
    """'individual 8', '4 individuals (1, 5, 16, 20)', 'everyone present (50)' + clip."""
    of = f" of clip '{clip}'" if clip else ""
    if agent == "all":
        return f"everyone present{of.replace(' of', ' in')} ({n})"
    if n == 1:
        return f"individual {ids[0]}{of}"
    shown = f" ({', '.join(map(str, ids))})" if len(ids) <= 6 else ""
    return f"{n} individuals{shown}{of}"


def _time(op, stage):
    """Seconds of a constraint entry's frame on the graph (without a graph: 'frame f',
    or 'plane k' numbered from 1 as the view shows it, for ``sample = k - 1``)."""
    if stage is None:
        return f"plane {int(op['sample']) + 1}" if "sample" in op else f"frame {op['frame']}"
    g = stage.graph
    f = stage.resolver.frame(op, "describe")
    return f"{sig((f - g.motion.frame0) / g.motion.fps)} s"


def _path_phrase(op, stage):
    """A path entry in words: who follows which curve, when, keeping what."""
    if "group" in op:
        who = f"the centroid of group '{op['group']}'"
    else:
        ids = op["agent"] if isinstance(op["agent"], list) else [op["agent"]]
        who = _who(len(ids), ids, op["agent"], op.get("clip"))
        who = who if len(ids) == 1 and op["agent"] != "all" else f"the centroid of {who}"
    a, b = op["frames"]
    if stage is not None:
        g = stage.graph
        a, b = (f"{sig((f - g.motion.frame0) / g.motion.fps)} s" for f in (a, b))
    else:
        a, b = f"frame {a}", f"frame {b}"
    keep = ("keeping the walking speed (the time warp re-times it)"
            if op.get("keep") == "speed" else "keeping the frame count")
    return (f"leads {who} along a {op.get('curve', 'polyline')} through {len(op['points'])} "
            f"points from {a} to {b}, {keep}")


def _constraint_phrase(op, n, ids, when):
    kind, who = op["op"], _who(n, ids, op["agent"], op.get("clip"))
    if kind in ("pin", "drag"):
        verb = "pins" if kind == "pin" else "drags"
        if "by" in op:
            return f"{verb} {who} by {pair(op['by'])} at {when}"
        if "at" in op:
            if n == 1 and not isinstance(op["agent"], list):
                return f"{verb} {who} to {pair(op['at'])} at {when}"
            return f"{verb} {who} to given positions at {when}"
        return f"{verb} {who} at {when}"
    if kind == "release":
        return f"releases {who} at {when}"
    if kind == "velocity":
        return f"sets the velocity of {who} to {pair(op['velocity'], 'm/s')} at {when}"
    if kind == "relative":
        off = f"at {pair(op['offset'])} from" if "offset" in op else "at its offset from"
        return f"keeps {who} {off} individual {op['other']} at {when}"
    if kind == "line":
        return (f"keeps {who} on the line through {pair(op['point'])} along "
                f"{pair(op['direction'], '')} at {when}")
    return f"{kind} {who} at {when}"


def constraint_phrases(scene, stage=None) -> list[str]:
    """The constraint layer in words; consecutive entries of the same kind, time,
    clip and offset are told as one ('pins 5 individuals at 0 s')."""
    made = stage.layer.made if stage is not None else {}
    groups = []
    for k, op in enumerate(scene.constraints):
        if op["op"] == "path":
            groups.append([("path", k), op, 0, [], _path_phrase(op, stage)])
            continue
        ids = op["agent"] if isinstance(op["agent"], list) else [op["agent"]]
        n = made.get(k, len(ids)) if op["agent"] == "all" else len(ids)
        when = _time(op, stage)
        key = (op["op"], when, op.get("clip"), tuple(op["by"]) if "by" in op else None,
               "at" in op, op["agent"] == "all")
        if groups and groups[-1][0] == key and op["op"] in ("pin", "drag", "release") \
                and "at" not in op and op["agent"] != "all":
            g = groups[-1]
            g[2] += n
            g[3] += ids
        else:
            groups.append([key, op, n, list(ids), when])
    return [when if op["op"] == "path" else _constraint_phrase(op, n, ids, when)
            for _, op, n, ids, when in groups]


def _clips(names):
    names = [f"'{n}'" for n in names]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def compose_phrases(scene) -> list[str]:
    out = []
    merges = []
    for op in scene.compose + [{"op": None}]:
        if op["op"] == "merge":
            merges.append(op)
            continue
        if merges:
            if len(merges) == 1:
                out.append(f"merges clips {_clips(merges[0]['clips'])} into one group")
            else:
                out.append(f"merges {len(merges)} sets of clips into one group each ("
                           + "; ".join(" + ".join(m["clips"]) for m in merges) + ")")
            merges = []
        kind = op["op"]
        if kind is None:
            break
        c = op.get("clip")
        if kind == "split_time":
            out.append(f"splits clip '{c}' in time at frame {op['frame']}")
        elif kind == "split_group":
            names = op.get("names")
            into = f" into {_clips(names)}" if names else ""
            out.append(f"splits clip '{c}' by group{into} ({len(op['agents'])} individuals in the first)")
        elif kind == "stitch":
            out.append(f"stitches clip '{op['clips'][1]}' onto the end of '{op['clips'][0]}' (§5)")
        elif kind == "duplicate":
            out.append(f"duplicates clip '{c}'" + (f" as '{op['name']}'" if "name" in op else ""))
        elif kind == "place":
            bits = [f"at {pair(op['translation'])}" if "translation" in op else "",
                    f"from frame {op['start']}" if "start" in op else "",
                    f"turned {sig(op['angle'])} rad" if "angle" in op else ""]
            out.append(f"places clip '{c}' " + " ".join(b for b in bits if b))
        elif kind == "move":
            bits = [f"by {pair(op['by'])}" if "by" in op else "",
                    f"turned {sig(op['rotate'])} rad" if "rotate" in op else "",
                    f"shifted {op['shift']} frames" if "shift" in op else ""]
            out.append(f"moves clip '{c}' " + " ".join(b for b in bits if b))
        elif kind == "remove":
            out.append(f"removes clip '{c}'")
        elif kind == "rename":
            out.append(f"renames clip '{c}' to '{op['name']}'")
        else:
            out.append(f"{kind} on clip '{c}'")
    return out


def post_phrases(scene) -> list[str]:
    out = []
    held = ", holding the pins and drags" if scene.constraints else ""
    for op in scene.post:
        kind = op["op"]
        thr = op.get("threshold", scene.threshold)
        extra = []
        walk = getattr(scene, "walkable", None)
        obs = [o for o in scene.obstacles if o is not walk]
        if obs and kind != "timewarp":
            n = len(obs)
            extra.append(f"keeps everyone out of the {f'{n} obstacles' if n > 1 else 'obstacle'}"
                         + (f" by {sig(op['clearance'])} m" if op.get("clearance") else ""))
        if walk is not None and kind != "timewarp":
            extra.append(f"keeps everyone {sig(thr / 2)} m (a body radius) inside the walkable area")
        if op.get("hold") == "clip":
            extra.append("with the first and last planes held")
        if "sample_every" in op:
            extra.append(f"on planes every {op['sample_every']} frames")
        tail = (", " + ", ".join(extra)) if extra else ""
        if kind == "collisions":
            out.append(f"removes collisions at {sig(thr)} m between centres{tail}{held}")
        elif kind == "timewarp":
            out.append(f"re-times the motion so everyone walks close to their original speed "
                       f"(time warp, Eq. 12){held}")
        else:
            out.append(f"removes collisions at {sig(thr)} m{tail}, re-times (Eq. 12) and resamples "
                       f"with splines{held}")
    return out


def solver_phrase(scene) -> str:
    """Non-default [solver] weights in words ('' when all default)."""
    s = {**DEFAULT_SOLVER, **scene.solver}
    bits = []
    if not s["scale_compensation"]:
        bits.append("step 1 only (no scale compensation)")
    for k, sym in (("alpha", "α"), ("beta", "β")):
        if float(s[k]) != DEFAULT_SOLVER[k]:
            bits.append(f"{sym} = {sig(float(s[k]))}"
                        + (" (no spatiotemporal term)" if k == "beta" and float(s[k]) == 0 else ""))
    return ", ".join(bits)


def changes_in_words(scene, stage=None) -> str:
    """The compose, constraint and post entries as one sentence."""
    first = compose_phrases(scene) + constraint_phrases(scene, stage)
    post = post_phrases(scene)
    text = ", ".join(first)
    if post:
        text = (text + ", then " if text else "") + ", then ".join(post)
    if not text:
        return "No compose, constraint or post entries: the source as it is."
    sp = solver_phrase(scene)
    if sp and scene.constraints:
        text += f"; solved with {sp}"
    return text[0].upper() + text[1:] + "."
