"""solver/__init__.py: the public names of the README load on first use from
their home modules; `import solver` alone does not pull in scipy."""
import subprocess
import sys

import pytest

import solver


def test_every_public_name_resolves_to_its_home_module():
    assert len(solver.__all__) == len(set(solver.__all__))
    for name in solver.__all__:
        obj = getattr(solver, name)
        home = solver._HOME.get(name)
        if home is not None:
            assert obj.__module__ == f"solver.{home}" or obj.__module__.startswith(f"solver.{home}."), name
    assert set(solver._HOME) <= set(solver.__all__)
    assert set(solver.__all__) <= set(dir(solver))


def test_the_names_are_the_modules_objects():
    from solver.motion import Motion
    from solver.post.collisions import avoid_collisions
    assert solver.Motion is Motion and solver.avoid_collisions is avoid_collisions


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'solver' has no attribute 'Editr'"):
        solver.Editr


def test_importing_solver_or_its_errors_does_not_load_scipy():
    code = ("import sys, solver, solver.errors; "
            "print('scipy' in sys.modules, 'solver.editor' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=str(__import__('pathlib').Path(solver.__file__).parent.parent))
    assert out.stdout.split() == ["False", "False"]
