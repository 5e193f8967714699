"""The bundled notebook (examples/edit-a-crowd.ipynb) executed headless by
nbclient on a real kernel: its drag in code moves the individual, stviz.show
serves the editor from the kernel (an iframe whose page answers), and the
PedPy figure is drawn."""
from __future__ import annotations

import base64
import io
import os
import re
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from serve_common import need

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "edit-a-crowd.ipynb"


def test_the_example_notebook_runs_and_draws(rendering):
    try:
        import nbclient
        import nbformat
        import trame_pyvista  # noqa: F401
    except ImportError as e:
        need(f"{e.name} (pip install -e '.[test]')", False)
    nb = nbformat.read(EXAMPLE, as_version=4)
    root = str(EXAMPLE.parent.parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]))
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(EXAMPLE.parent)}})
    answered = {}
    with client.setup_kernel(env=env):
        for i, cell in enumerate(nb.cells):
            client.execute_cell(cell, i)
            # the page the iframe shows answers while the kernel serves it
            for out in cell.get("outputs", []):
                html = out.get("data", {}).get("text/html", "")
                m = re.search(r'src="(http://127\.0\.0\.1:\d+/)"', html)
                if m:
                    with urllib.request.urlopen(m[1] + "index.html", timeout=30) as r:
                        answered[m[1]] = (r.status, r.read(2000))
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    moved = re.search(r"moved (\d+\.\d+) m; (\d+) of (\d+) vertices followed", text)
    assert moved and 1.0 < float(moved[1]) < 2.0 and int(moved[2]) > 5, text
    assert answered and all(s == 200 and b"<html" in body.lower() for s, body in answered.values())
    pngs = [o["data"]["image/png"] for o in outputs if "image/png" in o.get("data", {})]
    assert len(pngs) == 1
    from PIL import Image
    img = np.asarray(Image.open(io.BytesIO(base64.b64decode(pngs[0]))).convert("L")).astype(float)
    assert img.shape[1] > 600 and img.std() > 10              # a figure, not a blank
    assert "speed-density relation kept:" in text


def test_one_kernel_serves_one_session(monkeypatch):
    """stviz.serve.notebook.show refuses a second session while one is served."""
    pytest.importorskip("trame_pyvista")
    from solver.dev.synth import two_rows
    from solver.errors import StvizError
    from stviz.app.session import Session
    from stviz.serve import notebook
    served = type("Served", (), {"session": object()})()
    monkeypatch.setitem(notebook._shown, "app", served)
    with pytest.raises(StvizError, match="another session"):
        notebook.show(Session.for_motion(two_rows()))
