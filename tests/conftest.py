import os
from pathlib import Path

import pytest

from solver.errors import StvizError

ROOT = Path(__file__).resolve().parents[1]
# shared data beside the checkout (CI lays shared/ next to the clone)
SHARED = Path(os.environ.get("STVIZ_SHARED", ROOT.parent / "shared"))
DATA = SHARED / "data" / "ethucy"
SCENES = ROOT / "scenes"
# where stviz records saved scenes (stviz.paths): a fresh folder for the test run,
# so tests neither read nor add to the user's record (subprocesses inherit it)
import tempfile as _tempfile
os.environ["STVIZ_STATE_DIR"] = _tempfile.mkdtemp(prefix="stviz-test-state-")


def data_file(name):
    for d in (DATA, SCENES / "data"):
        if (d / name).exists():
            return d / name
    pytest.skip(f"{name} not available")


@pytest.fixture(scope="session")
def rendering():
    """An off-screen rendering backend; without one the view tests skip on a
    developer's machine and fail in CI (where one must exist)."""
    from stviz.backend import check_backend
    try:
        check_backend()
    except StvizError as e:
        if os.environ.get("CI"):
            pytest.fail(f"no rendering backend in CI: {e}")
        pytest.skip(str(e))


SNAPSHOT = Path(__file__).parent / "snapshots" / "measured.json"


@pytest.fixture(scope="session")
def snapshot():
    """Numbers measured on the bundled data, kept in one regenerable file
    (tests/snapshots/measured.json; STVIZ_UPDATE_SNAPSHOT=1 rewrites it).  The
    tests assert their properties; the snapshot only says a number moved."""
    import json
    update = os.environ.get("STVIZ_UPDATE_SNAPSHOT") == "1"
    data = json.loads(SNAPSHOT.read_text()) if SNAPSHOT.exists() else {}

    def check(key, value, rel=0.05, abs=1e-9):
        if update or key not in data:
            if not update and os.environ.get("CI"):
                pytest.fail(f"snapshot {key} missing from {SNAPSHOT}; regenerate with STVIZ_UPDATE_SNAPSHOT=1")
            data[key] = float(value)
            return
        assert value == pytest.approx(data[key], rel=rel, abs=abs), \
            f"{key}: {value:.6g} moved from {data[key]:.6g} (STVIZ_UPDATE_SNAPSHOT=1 after an intended change)"

    yield check
    if update or not SNAPSHOT.exists() or set(data) - set(json.loads(SNAPSHOT.read_text() or "{}")):
        SNAPSHOT.parent.mkdir(exist_ok=True)
        SNAPSHOT.write_text(json.dumps(dict(sorted(data.items())), indent=1) + "\n")


@pytest.fixture(autouse=True)
def _fresh_input_registry():
    """Each test is its own command: the files earlier tests read (by device and
    inode, which a new tmpfs or a deleted temp file hands out again) are not its
    inputs."""
    from solver.io import files
    saved = set(files._INPUTS)
    files._INPUTS.clear()
    yield
    files._INPUTS.clear()
    files._INPUTS.update(saved)
