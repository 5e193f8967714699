"""Every name of solver.__all__ is the documented object, whichever modules
were imported first: a submodule named like a public function (an import of
it sets the package attribute) would replace the function with the module."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import solver

ROOT = Path(__file__).resolve().parent.parent
FIRST = ["solver.compose", "solver.scene.replay", "solver.post.postprocess", "solver.dev.figures"]


@pytest.mark.parametrize("first", FIRST)
def test_no_public_name_is_a_module_after_any_import(first):
    code = (f"import json, types, {first}, solver; print(json.dumps(sorted("
            "n for n in solver.__all__ if isinstance(getattr(solver, n), types.ModuleType))))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=ROOT, check=True)
    assert json.loads(out.stdout) == []


def test_no_direct_submodule_bears_a_public_name():
    children = {p.stem for p in (ROOT / "solver").glob("*.py")} | \
        {p.name for p in (ROOT / "solver").iterdir() if (p / "__init__.py").exists()}
    assert sorted(children & set(solver.__all__)) == []
