"""The editor on TOML scene files: its edits join the scene's edit list, saved and
replayed; composition keys (issue 4) and the collision pass (issue 5).

Real VTK objects on an off-screen window, driven by interactor events (see
test_view.py for the event helpers); no mocks.
"""
import hashlib

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from solver import StvizError  # noqa: E402
from solver.io import write_csv  # noqa: E402
from solver.motion import Motion  # noqa: E402
from solver.scene.document import load_scene
from solver.scene.replay import run_scene  # noqa: E402
from stviz.cli import main  # noqa: E402
from stviz.spacetime import SpaceTimeBuilder  # noqa: E402
from stviz.session import Session, open_session  # noqa: E402
from stviz.view import EditorView  # noqa: E402

from test_view import SIZE, UI, small_motion  # noqa: E402

THRESHOLD = 0.5


pytestmark = pytest.mark.usefixtures("rendering")


def two_groups() -> Motion:
    """Two rows of three walking through each other head on, 0.2-0.3 m apart
    sideways: they collide in the middle (threshold 0.5 m), not at the ends."""
    F, fps = 26, 5.0
    x = np.linspace(-3.5, 3.5, F)
    P = np.zeros((F, 6, 2))
    for k, y in enumerate([-0.8, 0.0, 0.8]):
        P[:, k] = np.column_stack([x, np.full(F, y)])
    for k, y in enumerate([-0.5, 0.3, 1.1]):
        P[:, 3 + k] = np.column_stack([-x, np.full(F, y)])
    return Motion(P, [1, 2, 3, 4, 5, 6], fps)


ONE_CLIP = """
[scene]
name = "marching"

[[clips]]
name = "crowd"
source = "group.csv"
fps = 10

[graph]
sample_every = 10
prune_factor = 4.0

# a comment the user wrote
[[edits]]
op = "pin"
agent = 0
sample = 0
"""

TWO_CLIPS = """
[scene]
name = "two small groups"
sample_every = 1
threshold = {threshold}

[[clips]]
name = "a"
source = "groups.csv"
fps = 5
agents = [1, 2, 3]

[[clips]]
name = "b"
source = "groups.csv"
fps = 5
agents = [4, 5, 6]
"""


def sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def one_clip(tmp_path):
    write_csv(small_motion(), tmp_path / "group.csv")
    (tmp_path / "scene.toml").write_text(ONE_CLIP)
    return tmp_path / "scene.toml"


@pytest.fixture
def two_clips(tmp_path):
    write_csv(two_groups(), tmp_path / "groups.csv")
    (tmp_path / "scene.toml").write_text(TWO_CLIPS.format(threshold=THRESHOLD))
    return tmp_path / "scene.toml"


class SceneUI(UI):
    """test_view.UI on a scene session, with the terminal lines of a postprocess."""

    def __init__(self, session, lines=None):
        self.session = session
        self.graph = session.graph
        self.plotter = pv.Plotter(off_screen=True, window_size=list(SIZE))
        self.plotter.disable_anti_aliasing()
        self.builder = SpaceTimeBuilder(self.plotter, session.graph, session.editor.positions,
                                      session.obstacles, original=session.original_positions())
        self.builder.camera("iso")
        log = (lambda line: lines.append(line)) if lines is not None else None
        self.view = EditorView(self.plotter, self.builder, session, log=log)
        self.plotter.show(auto_close=False)
        self.iren = self.plotter.iren.interactor
        self.ren = self.plotter.renderer

    def sync(self):
        """After a rebuild the view has a new graph and scene."""
        self.graph, self.builder = self.view.graph, self.view.builder

    def click(self, v, **kw):
        x, y = np.round(self.display(v)).astype(int)
        self.press(x, y, **kw)
        self.release(x, y, **kw)

    def pickable(self, mask=None):
        """Vertices (in `mask`) that a click on their drawn centre picks."""
        out = []
        for v in np.nonzero(np.ones(self.graph.V, bool) if mask is None else mask)[0]:
            x, y = np.round(self.display(v)).astype(int)
            if 20 < x < SIZE[0] - 20 and 20 < y < SIZE[1] - 20 and self.view.pick(x, y) == v:
                out.append(int(v))
        return out

    def xy(self):
        p = self.points()
        return p[:, 0] + 1j * p[:, 1]


def by_agent(graph, z):
    """{(agent id, sample): position}: positions independent of the column order."""
    return {(str(graph.ids[a]), int(s)): complex(p) for a, s, p in zip(graph.vagent, graph.vsample, z)}


def closest_approach(graph, z, substeps=64) -> float:
    """Independent dense check: the smallest distance between two individuals over
    the piecewise-linear trajectories through the vertices, sampled `substeps`
    times per interval (not the solver's analytic test)."""
    P = graph.to_array(z)                                    # (T, N, 2), NaN where absent
    u = np.linspace(0.0, 1.0, substeps + 1)[None, :, None, None]
    Q = P[:-1, None] + u * (P[1:, None] - P[:-1, None])      # (T-1, S, N, 2)
    d = np.linalg.norm(Q[:, :, :, None] - Q[:, :, None, :], axis=-1)
    n = d.shape[-1]
    d[..., np.arange(n), np.arange(n)] = np.inf
    return float(np.nanmin(d))


def test_drag_save_reload_reproduces_positions_and_keeps_the_source(one_clip, tmp_path):
    src = tmp_path / "group.csv"
    digest = sha(src)
    ses = open_session(one_clip)
    ui = SceneUI(ses)
    try:
        g = ui.graph
        pinned = g.vertex(0, 0)
        assert ui.editor.kind == {pinned: "pin"}             # the file's pin is live in the view
        v = [u for u in ui.isolated_vertices() if u != pinned][0]
        x, y = ui.drag(v, 30, 12)
        hit = ui.ray_plane(x, y, ui.builder.z[v])
        assert abs(ui.editor.fixed[v] - complex(hit[0], hit[1])) < 1e-6
        ui.key("s")
        assert "saved 2 entries" in ui.view.message
        doc = load_scene(one_clip)
        assert doc.constraints[0] == {"op": "pin", "agent": 0, "sample": 0}   # kept as written
        drag = dict(doc.constraints[1])
        at = drag.pop("at")
        frame = int(g.sample_frames[g.vsample[v]] + g.motion.frame0)
        assert drag == {"op": "drag", "agent": g.ids[g.vagent[v]], "frame": frame}
        assert at == [ui.editor.fixed[v].real, ui.editor.fixed[v].imag]   # the target, exactly
        assert doc.sample_every == 10 and doc.graph == {"prune_factor": 4.0}
        assert "# a comment the user wrote" in one_clip.read_text()        # comments kept
        # reopening replays to the same positions, bit for bit
        again = open_session(one_clip)
        assert again.editor.fixed == ui.editor.fixed
        np.testing.assert_array_equal(again.editor.positions, ui.editor.positions)
        np.testing.assert_allclose(ui.xy(), ui.editor.positions, rtol=0, atol=1e-9)
        replay = run_scene(load_scene(one_clip)).motion.positions
        np.testing.assert_array_equal(replay, ses.motion().positions)
        # --save-as elsewhere: the sources are found from there too
        out = tmp_path / "elsewhere" / "copy.toml"
        out.parent.mkdir()
        ses.save(out)
        np.testing.assert_array_equal(open_session(out).editor.positions, ui.editor.positions)
        with pytest.raises(StvizError, match="refusing"):
            ses.save(src)
        assert sha(src) == digest                            # the source is never written
    finally:
        ui.close()


def test_split_group_by_selection_keeps_the_constraints_live_and_undoes(one_clip):
    ses = open_session(one_clip)
    ui = SceneUI(ses)
    try:
        g = ui.graph
        before = (ui.editor.positions.copy(), ui.points(), list(ses.compose))
        chosen = []
        for v in ui.isolated_vertices():
            a = g.ids[g.vagent[v]]
            if a not in chosen and a != 0:
                ui.click(v)
                ui.key("i")                                  # the individual's whole trajectory
                chosen.append(a)
            if len(chosen) == 2:
                break
        assert len(ui.view.selection) == sum(np.sum(g.vid[:, g.motion.index_of(a)] >= 0)
                                             for a in chosen)
        ui.key("k")
        ui.sync()
        tl = ses.timeline_before
        assert tl.names == ["crowd.1", "crowd.2"]
        assert sorted(tl.clip("crowd.1").motion.ids) == sorted(chosen)
        assert sorted(tl.clip("crowd.2").motion.ids) == sorted(set(g.ids) - set(chosen))
        assert ses.compose[-1] == {"op": "split_group", "clip": "crowd", "agents": chosen}
        # the two clips are groups of their own: no formation edge between them
        G = ui.graph
        e = G.formation_edges
        clip = np.asarray(G.motion.clip, dtype=object)[G.vagent]
        assert len(e) and np.all(clip[e[:, 0]] == clip[e[:, 1]])
        # the file's pin is still live, and a split moves nobody
        assert list(ui.editor.kind.values()) == ["pin"]
        new = by_agent(ui.graph, ui.xy())
        old = by_agent(g, before[0])
        assert new.keys() == old.keys()
        assert max(abs(new[k] - old[k]) for k in old) < 1e-9
        ui.key("z")
        ui.sync()
        assert ses.timeline_before.names == ["crowd"] and ses.compose == before[2]
        np.testing.assert_array_equal(ui.editor.positions, before[0])
        np.testing.assert_array_equal(ui.points(), before[1])
        ui.key("y")                                          # and back
        assert ses.timeline_before.names == ["crowd.1", "crowd.2"]
    finally:
        ui.close()


def test_collision_key_separates_the_groups_cancel_and_undo(two_clips):
    ses = open_session(two_clips)
    lines = []
    ui = SceneUI(ses, lines)
    try:
        before = (ui.editor.positions.copy(), ui.points(), list(ses.post))
        assert closest_approach(ui.graph, ui.xy()) < 0.7 * THRESHOLD   # the scene collides
        # Esc during the run (the progress callback lets the event through) cancels it
        ui.view.progress_hooks.append(lambda stage, it, info: ui.key("Escape"))
        ui.key("c")
        assert "cancelled" in ui.view.message and ses.post == before[2]
        np.testing.assert_array_equal(ui.points(), before[1])
        ui.view.progress_hooks.clear()
        seen = []
        info = ui.view.overlays.info
        ui.view.progress_hooks.append(lambda stage, it, i: seen.append(ui.view.overlays.text))
        ui.key("c")
        assert ses.post == [{"op": "collisions"}] and not ses.stale
        assert any("pass 0" in s and "Esc: cancel" in s for s in seen)       # overlay progress
        assert any("pass 0" in ln for ln in lines) and "no collisions" in lines[-1]  # terminal
        assert closest_approach(ui.graph, ui.xy()) >= THRESHOLD * (1 - 1e-9)
        m = ses.motion()                                     # every frame of the result too
        d = np.linalg.norm(m.positions[:, :, None] - m.positions[:, None], axis=-1)
        d[:, np.arange(6), np.arange(6)] = np.inf
        assert d.min() >= THRESHOLD * (1 - 1e-9)
        # the result is drawn as the edited tubes; the original ones stay where they were
        np.testing.assert_allclose(ui.builder.meshes["original"].points, before[1], atol=1e-12)
        assert np.abs(ui.points() - before[1]).max() > 0.05
        after = ui.points()
        ui.key("s")
        np.testing.assert_array_equal(run_scene(load_scene(two_clips)).motion.positions, m.positions)
        ui.key("z")
        assert ses.post == []
        np.testing.assert_array_equal(ui.editor.positions, before[0])
        np.testing.assert_array_equal(ui.points(), before[1])
        ui.key("y")
        np.testing.assert_array_equal(ui.points(), after)
    finally:
        ui.close()


def test_a_drag_marks_the_postprocess_stale(two_clips):
    ses = open_session(two_clips)
    ui = SceneUI(ses, [])
    try:
        ui.key("c")
        assert not ses.stale
        v = ui.pickable()[0]
        ui.drag(v, 15, 5)
        assert ses.stale
        info = ui.view.overlays.info
        assert "postprocess: stale" in ui.view.overlays.text
    finally:
        ui.close()


def test_duplicate_then_ctrl_drag_moves_the_copy_rigidly(two_clips):
    ses = open_session(two_clips)
    ui = SceneUI(ses)
    try:
        n_actors = ui.ren.GetActors().GetNumberOfItems()
        g = ui.graph
        v = ui.pickable(ses.clip_vertices("a"))[0]
        ui.click(v)
        ui.key("d")
        ui.sync()
        tl = ses.timeline_before
        assert tl.names == ["a", "b", "a.copy"]
        src, dup = tl.clip("a").placed().positions, tl.clip("a.copy").placed().positions
        by = ses.compose[-1]["by"]
        np.testing.assert_allclose(dup - src, np.broadcast_to(by, src.shape), atol=1e-9)
        assert ui.ren.GetActors().GetNumberOfItems() == n_actors     # rebuilt, not piled up
        # ctrl-drag a vertex of the copy: the whole copy follows, in place, then one 'move'
        mask = ses.clip_vertices("a.copy")
        w = ui.pickable(mask)[0]
        base = ui.xy()
        x, y = np.round(ui.display(w)).astype(int)
        ui.press(x, y, ctrl=True)
        ui.move(x + 10, y + 5, ctrl=True)
        ui.move(x + 20, y - 10, ctrl=True)
        moving = ui.xy()                                    # drawn before the release
        hit = ui.ray_plane(x + 20, y - 10, ui.builder.z[w])
        off = complex(hit[0], hit[1]) - base[w]
        np.testing.assert_allclose(moving[mask], base[mask] + off, atol=1e-6)
        np.testing.assert_array_equal(moving[~mask], base[~mask])
        ui.release(x + 20, y - 10, ctrl=True)
        ui.sync()
        assert ses.compose[-1]["op"] == "move" and ses.compose[-1]["clip"] == "a.copy"
        assert abs(complex(*ses.compose[-1]["by"]) - off) < 1e-6
        moved = ses.timeline_before.clip("a.copy").placed().positions
        np.testing.assert_allclose(moved - dup, np.broadcast_to([off.real, off.imag], dup.shape),
                                   atol=1e-9)
        ui.key("z")
        ui.key("z")
        ui.sync()
        assert ses.timeline_before.names == ["a", "b"] and ses.compose == []
        np.testing.assert_array_equal(ui.editor.positions, open_session(two_clips).editor.positions)
        assert ui.graph.V == g.V
    finally:
        ui.close()


def test_split_in_time_stitch_back_and_merge(two_clips):
    ses = open_session(two_clips)
    ui = SceneUI(ses)
    try:
        F = ses.motion().n_frames
        ui.key("m")                                          # merge a and b
        assert ses.timeline_before.names == ["a+b"]
        s = ui.view.builder.sample
        frame = int(ui.view.graph.sample_frames[s])
        ui.key("K")                                          # split at the highlighted plane
        tl = ses.timeline_before
        assert tl.names == ["a+b.1", "a+b.2"]
        assert (tl.clip("a+b.1").stop - 1, tl.clip("a+b.2").start) == (frame, frame)
        ui.key("j")                                          # stitch the only two back
        tl = ses.timeline_before
        assert len(tl.names) == 1 and tl.clips[0].motion.n_frames == F
        assert [e["op"] for e in ses.compose] == ["merge", "split_time", "stitch"]
        ui.key("s")
        again = open_session(two_clips)
        np.testing.assert_array_equal(again.editor.positions, ui.view.session.positions)
    finally:
        ui.close()


def test_postprocess_key_retimes_saves_and_undoes(two_clips):
    ses = open_session(two_clips)
    ui = SceneUI(ses, [])
    try:
        before = ui.points()
        ui.key("w")
        assert ses.post == [{"op": "postprocess"}]
        assert ses.post_result[0].names == ["result"]        # re-timed: one clip
        assert ses.last_post.ok and ses.last_post.frames_ok
        m = ses.motion()
        d = np.linalg.norm(m.positions[:, :, None] - m.positions[:, None], axis=-1)
        d[:, np.arange(6), np.arange(6)] = np.inf
        assert np.nanmin(d) >= THRESHOLD * (1 - 1e-9)        # the resampled frames keep it
        ui.key("s")
        replay = run_scene(load_scene(two_clips)).motion.positions
        np.testing.assert_array_equal(replay, m.positions)
        ui.key("z")
        assert ses.post == [] and ses.timeline_before.names == ["a", "b"]
        np.testing.assert_array_equal(ui.points(), before)
    finally:
        ui.close()


@pytest.mark.parametrize("layer", [
    {},                                                        # no edits yet
    {"constraints": [{"op": "pin", "agent": 1, "sample": 0}]},
    {"constraints": [{"op": "pin", "agent": 1, "sample": 0, "clip": "a"},
                     {"op": "pin", "agent": 4, "sample": 3}]},
    {"constraints": [{"op": "pin", "agent": [4, 5], "sample": 3},
                     {"op": "drag", "agent": 1, "sample": 10, "at": [0.0, -2.0], "clip": "a"}]},
    {"compose": [{"op": "merge", "clips": ["a", "b"]}],
     "constraints": [{"op": "pin", "agent": "all", "sample": 3}]},
    {"edits": [{"op": "pin", "agent": 4, "sample": 3}, {"op": "merge", "clips": ["a", "b"]}]},
])
def test_constraints_made_in_a_session_replay_bit_for_bit(two_clips, layer):
    import tomllib

    import tomlkit
    doc = tomllib.loads(two_clips.read_text())
    doc.update(layer)
    two_clips.write_text(tomlkit.dumps(doc))
    ses = open_session(two_clips)
    v = ses.graph.vertex(2, 12)
    ses.end_drag({v: complex(1.0, 1.5)})
    ses.save()
    again = open_session(two_clips)
    np.testing.assert_array_equal(again.editor.positions, ses.editor.positions)        # bit for bit
    np.testing.assert_array_equal(run_scene(load_scene(two_clips)).motion.positions,
                                  ses.motion().positions)
    assert load_scene(two_clips).constraints[-1]["op"] == "drag"


def test_a_trajectory_file_is_a_one_clip_scene_in_the_window(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    src = tmp_path / "group.csv"
    write_csv(small_motion(), src)
    u = UI(Session.open(src, fps=10))
    try:
        u.key("m")
        assert "only one clip" in u.view.message
        u.key("c")
        assert u.session.post == [{"op": "collisions"}]
    finally:
        u.close()


def test_shot_of_a_scene_file_and_scene_only_options(two_clips, tmp_path, capsys):
    out = tmp_path / "shot.png"
    assert main(["shot", str(two_clips), "-o", str(out), "--size", "160x120"]) == 0
    from PIL import Image
    img = np.asarray(Image.open(out).convert("RGB")).astype(float)
    assert img.std() > 5
    assert main(["shot", str(two_clips), "-o", str(out), "--fps", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fps" in err[0] and "TOML" in err[0]
