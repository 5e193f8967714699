import os
from pathlib import Path

import pytest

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
