"""`stviz serve`: the editor in a browser (and in a notebook, stviz.show).

* page.py    -- the trame app: the server-rendered view (the window's own
                parts, stviz.view), the toolbar, the constraint list, status
* access.py  -- who may reach it: 127.0.0.1 by default; any other host needs
                the token (403 without it)
* download.py -- the edited motion in the export formats, as bytes for the browser
* rules.py   -- the review's rules measured on the session, live (off the loop)
* plan.py    -- what the plan-view playback draws
* latency.py -- mouse event to next frame shown, in a real Chromium (a developer's tool)
"""
from __future__ import annotations

import asyncio
import queue

from solver.errors import StvizError

from .access import LOCAL_HOSTS, check_host, new_token, token_middleware
from .page import Page

__all__ = ["App", "LOCAL_HOSTS", "Page", "check_host", "new_token", "token_middleware"]


class App:
    """The editor served on `session`: run() blocks (the command), start() runs it
    in a thread of its own (notebooks, tests) and returns the URL.  trame keeps
    one server per process: one App at a time."""

    def __init__(self, session, host="127.0.0.1", port=8080, token=None, trace=None,
                 size=(960, 640), time_scale=None, colour="individual", log=None):
        self.host, self.token = check_host(host, token)
        self.port = port
        self.log = log
        self.session = session
        self._page_args = dict(size=size, time_scale=time_scale, colour=colour, trace=trace, log=log)
        self.page = None
        self.url = None
        self.loop = None
        self.error = None
        self._listening = queue.Queue()

    def _build(self):
        """The page, made on the thread that renders (an OpenGL context is the
        thread's that made it)."""
        self.page = Page(self.session, **self._page_args)
        server = self.page.server
        if self.token:
            server.controller.on_server_bind.add(
                lambda wslink_server: wslink_server.app.middlewares.append(token_middleware(self.token)))
        server.controller.on_server_ready.add(self._ready)
        cli = server.cli                 # trame's own options are not ours: never read sys.argv
        parse = cli.parse_known_args
        cli.parse_known_args = lambda args=None, namespace=None: parse([], namespace)
        return server

    def _ready(self, **_):
        shown = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        shown = f"[{shown}]" if ":" in shown else shown
        self.url = f"http://{shown}:{self.page.server.port}/" + (f"?token={self.token}" if self.token else "")
        self.loop = asyncio.get_event_loop()
        self._listening.put(True)

    def _options(self, **kw):
        return dict(port=self.port, host=self.host, open_browser=False, show_connection_info=False,
                    disable_logging=True, timeout=0, **kw)

    def run(self, ready=None) -> int:
        """Serve until interrupted; `ready(url)` once it listens."""
        server = self._build()
        def listening(**_):             # one callback: trame does not keep their order
            self._ready()
            self._own_ctrl_c()
            if ready is not None:
                ready(self.url)
        server.controller.on_server_ready.discard(self._ready)
        server.controller.on_server_ready.add(listening)
        try:
            server.start(**self._options())
        except OSError as e:
            raise StvizError(f"cannot serve on {self.host} port {self.port}: "
                             f"{e.strerror or e}") from None
        return 0

    def _own_ctrl_c(self, **_):
        """Ctrl-C stops the server; with unsaved changes the first one only warns."""
        import signal
        self._warned = False

        def interrupted():
            ses = self.session
            if not ses.saved and ses.can_undo and not self._warned:
                self._warned = True
                if self.log is not None:
                    self.log("unsaved changes: 'save' in the page keeps them; Ctrl-C again stops "
                             "without saving")
                return
            asyncio.ensure_future(self.page.server.stop())
        try:
            asyncio.get_event_loop().add_signal_handler(signal.SIGINT, interrupted)
        except (NotImplementedError, RuntimeError, ValueError):      # not the main thread
            pass

    def start(self, timeout=120.0) -> str:
        """Serve from a thread of this process; the URL once it listens."""
        def main():
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            try:
                task = self._build().start(**self._options(exec_mode="task", thread=True))
                loop.run_until_complete(task)
            except Exception as e:          # the port taken, a scene the page cannot draw ...
                self.error = e
                self._listening.put(False)
        from stviz.app.jobs import serve_thread
        self.error = None
        self._thread = serve_thread(main)
        try:
            self._listening.get(timeout=timeout)
        except queue.Empty:
            pass
        if self.url is None or self.error is not None:
            raise StvizError(f"stviz serve: the server did not start: {self.error or 'timed out'}")
        return self.url

    def call(self, fn, *args, timeout=120.0):
        """fn(*args) on the server's loop (where every edit runs); its result."""
        async def run():
            return fn(*args)
        return asyncio.run_coroutine_threadsafe(run(), self.loop).result(timeout)

    def stop(self, timeout=30.0):
        if self.loop is None:
            return
        asyncio.run_coroutine_threadsafe(self.page.server.stop(), self.loop).result(timeout)
        self._thread.join(timeout)
