"""stviz/serve/download.py: the page's download of the edited motion (the export's
writers into a temporary folder, handed over as bytes; the browser names no path)."""
import numpy as np
import pytest

from serve_common import copy_scene
from solver.errors import StvizError
from solver.io import read_motion
from stviz.serve.download import FORMATS, file_name, motion_bytes


@pytest.fixture(scope="module")
def edited(tmp_path_factory):
    from stviz.app.session import Session
    ses = Session.open(copy_scene(tmp_path_factory.mktemp("dl")))
    g = ses.graph
    v = int(g.plane(g.T // 2)[0])
    ses.drag_to({v: ses.positions[v] + 1.5 + 0.5j})
    ses.end_drag({v: ses.positions[v]})
    return ses


def same(a, b):
    """Two motions hold the same individuals, frames and positions (NaN where absent)."""
    assert [str(i) for i in a.ids] == [str(i) for i in b.ids]
    assert a.frame0 == b.frame0 and a.n_frames == b.n_frames
    pa, pb = np.asarray(a.positions), np.asarray(b.positions)
    assert np.array_equal(np.isnan(pa), np.isnan(pb))
    ok = ~np.isnan(pa)
    return float(np.abs(pa[ok] - pb[ok]).max())


@pytest.mark.parametrize("suffix", [".csv", ".txt", ".sqlite"])
def test_the_download_reads_back_as_the_sessions_motion(edited, tmp_path, suffix):
    name, data, mime = motion_bytes(edited, suffix)
    assert name == f"fig3-edited{suffix}" and mime == FORMATS[suffix][1] and data
    path = tmp_path / name
    path.write_bytes(data)
    back = read_motion(path, fps=edited.motion().fps)
    want = edited.motion()
    # the edit is in it: not the source's motion
    assert np.nanmax(np.abs(np.asarray(want.positions) - np.asarray(edited.timeline_before.motion().positions))) > 0.5
    assert same(back, want) <= 1e-9


def test_usd_download_is_a_stage_of_the_motion(edited):
    pytest.importorskip("pxr")
    name, data, _ = motion_bytes(edited, ".usda")
    assert name.endswith(".usda") and data.startswith(b"#usda")


def test_the_name_is_a_file_name_never_a_path(edited):
    class S:
        save_path = "/tmp/../etc/pass wd.scene.toml"

        class scene:
            name = "x"
    assert file_name(S, ".csv") == "pass_wd-edited.csv"
    S.save_path = None
    S.scene.name = "../../.."
    assert "/" not in file_name(S, ".csv") and file_name(S, ".csv").endswith("-edited.csv")


@pytest.mark.parametrize("bad", [".toml", ".py", "", "../x.csv", ".CSV/"])
def test_other_formats_are_refused(edited, bad):
    with pytest.raises(StvizError, match="download: unknown format"):
        motion_bytes(edited, bad)
