import os
from pathlib import Path

import pytest

from solver.errors import StvizError

ROOT = Path(__file__).resolve().parents[1]
# shared data beside the checkout (CI lays shared/ next to the clone)
SHARED = Path(os.environ.get("STVIZ_SHARED", ROOT.parent / "shared"))
DATA = SHARED / "data" / "ethucy"
SCENES = ROOT / "scenes"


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
