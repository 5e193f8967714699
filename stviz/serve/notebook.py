"""stviz.show: the editor's page in a Jupyter cell.  The page is served from a
thread of the kernel (stviz.serve.App on 127.0.0.1, a free port) and shown
in an iframe; on a remote kernel (JupyterHub, or `proxy=True`) the iframe goes
through jupyter-server-proxy's /proxy/PORT/ of the notebook server, so
nothing but the notebook's own port needs to be reachable."""
from __future__ import annotations

import os

from solver.errors import StvizError

_shown = {}                 # the one App of this kernel (trame keeps one server a process)


def show(scene, width="100%", height=760, proxy=None, **open_kw):
    """The editor on `scene` (a path, or a stviz.app.session.Session that code
    goes on editing: the page shows its changes when it next draws, and changes
    made in the page are the session's) embedded in the cell; returns the IPython
    display object (its `url` attribute: the page).  `open_kw`: Session.open's
    options (fps, window, sample_every, save_as)."""
    from stviz.app.session import Session

    from . import App

    session = scene if isinstance(scene, Session) else Session.open(scene, **open_kw)
    app = _shown.get("app")
    if app is not None and app.session is not session:
        raise StvizError("stviz.show: this kernel already serves another session (one per "
                         "kernel: restart the kernel, or show that session again)")
    if app is None:
        app = App(session, port=0)
        app.start()
        _shown["app"] = app
    else:
        app.call(lambda: app.page.view._refresh())     # edits made in code since
    url = app.url
    if proxy is None:
        proxy = "JUPYTERHUB_SERVICE_PREFIX" in os.environ
    if proxy:
        prefix = os.environ.get("JUPYTERHUB_SERVICE_PREFIX", "/")
        url = f"{prefix.rstrip('/')}/proxy/{app.page.server.port}/"
    from IPython.display import IFrame
    frame = IFrame(url, width=width, height=height)
    frame.url = url
    frame.app = app
    return frame
