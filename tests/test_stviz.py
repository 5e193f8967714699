"""stviz/__init__.py: stviz.show hands its arguments to stviz.serve.notebook.show."""
import sys
import types

import stviz


def test_show_delegates_to_the_notebook_module(monkeypatch):
    seen = {}
    fake = types.ModuleType("stviz.serve.notebook")
    fake.show = lambda scene, **kw: seen.update(scene=scene, kw=kw) or "frame"
    monkeypatch.setitem(sys.modules, "stviz.serve.notebook", fake)
    assert stviz.show("scenes/fig3.toml", height=500, fps=25) == "frame"
    assert seen == {"scene": "scenes/fig3.toml", "kw": {"height": 500, "fps": 25}}
