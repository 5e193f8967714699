"""The new edit core gives the old editor's answers (issue 18: behaviour unchanged).

tests/reference/edit_core.npz holds the outputs of the editor as it was before
the solver/edit/ redesign (commit 49fd73c, written by tests/edit_scenarios.py):
on a synthetic group, two rows, the fig5 and fig10 scenes and the real-data
scenes zara and students (UCY), with each scene's own constraints plus
scripted pins, a drag, a line, a velocity and a relative constraint; after the
solve, a drag move, a release, and (iterative path) the preview and the
background exact solve.  Every strategy is forced in turn (the large-graph
path by a small DIRECT_LIMIT).  The new core matched them to 1e-12 m.

Since the energies are assembled in one vectorised pass (issue 17: the same
matrices to 3e-16 relative, summed in another order) the outputs match to
1e-9 (relative to their size where it exceeds 1): the direct solves carry that
rounding through their conditioning (measured 4.4e-11 at most), PCG's answer
through its stopping at a relative residual of 1e-8 (3.1e-10), the energy is
a sum of terms far larger than itself (2.2e-11); the subspace preview, whose
reduced factorization carries a relative 1e-8 diagonal shift, to 1e-7 m
(measured 9.5e-9 m).  Before that change every output matched to 1e-12.
Since the preview's reduced system is solved through a per-graph factor and a
low-rank update (subspace_base.ReducedBase, Woodbury), the spline directions that
are near-dependent to rounding carry that factor's shift instead of the
constraint set's own: the preview moved by up to 3.8e-5 m on the group scene
(its RMS deviation from the exact answer 0.065913 m before and after) and 2.5
mm on zara, whose preview is 0.52 m RMS off the exact answer either way (0.52214
before, 0.52208 after), so a preview matches to 1e-2 m (relative where above
1).  PCG starts from that preview and its preconditioner's coarse level is that
solve, so its answer, which stops at a relative residual of 1e-8, moved by up to
1e-8 m (fig5, fig10, zara, rows): the iterative strategy's exact outputs match
to 1e-7.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import edit_scenarios as S  # noqa: E402

CASES = [(n, s) for n in S.GRAPHS for s in S.STRATEGIES if (n, s) not in S.SKIP]


@pytest.fixture(scope="module")
def reference():
    with np.load(S.REFERENCE) as f:
        return dict(f)


@pytest.mark.parametrize("name, strategy", CASES)
def test_new_core_matches_the_old_editor(reference, name, strategy):
    out = S.run(name, strategy)
    keys = sorted(k.split("/")[2] for k in reference if k.startswith(f"{name}/{strategy}/"))
    assert keys and sorted(out) == keys
    for k in keys:
        ref = reference[f"{name}/{strategy}/{k}"]
        err = float(np.max(np.abs(out[k] - ref)))
        tol = 1e-2 if "preview" in k else 1e-7 if strategy == "iterative" else 1e-9
        assert err <= tol * max(1.0, float(np.max(np.abs(ref)))), f"{k}: differs by {err:.3g}"
