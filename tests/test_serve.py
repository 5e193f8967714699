"""stviz/serve/__init__.py: App, the served editor (what it holds before it serves)."""
import pytest

pytest.importorskip("trame_pyvista")   # the serve extra (in the test extra: CI has it)

from solver.errors import StvizError  # noqa: E402
from stviz.serve import App, LOCAL_HOSTS  # noqa: E402


def test_a_local_app_needs_no_token_and_any_other_host_gets_a_fresh_one():
    s = object()                                  # the session is only held, not read
    for host in LOCAL_HOSTS:
        app = App(s, host=host, port=0)
        assert app.token is None and app.host == host and app.session is s
        assert app.url is None and app.page is None     # nothing served before start()
    a, b = App(s, host="0.0.0.0", port=0), App(s, host="0.0.0.0", port=0)
    assert a.token and b.token and len(a.token) >= 16 and a.token != b.token


def test_a_weak_token_is_refused_before_anything_is_served():
    with pytest.raises(StvizError, match="--token"):
        App(object(), host="0.0.0.0", port=0, token="short")


def test_stop_before_start_is_harmless():
    app = App(object(), port=0)
    app.stop()
    assert app.loop is None
