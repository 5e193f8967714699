"""`stviz serve SCENE`: the editor in a browser, on the same session as the window."""
from __future__ import annotations

from .common import add_scene_arguments, open_from_args, whole


def _size(text):
    from solver.errors import StvizError
    try:
        w, h = (int(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise StvizError(f"--size must be WIDTHxHEIGHT in pixels, got {text!r}") from None
    if not (200 <= w <= 4096 and 150 <= h <= 4096):
        raise StvizError(f"--size must be 200..4096 x 150..4096 pixels, got {w}x{h}")
    return w, h


def _check_port(host, port):
    """A StvizError when (host, port) cannot be bound now (in use, no such address)."""
    import socket

    from solver.errors import StvizError
    if port == 0:
        return
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise StvizError(f"--host {host}: {e.strerror}") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind(addr)
        except OSError as e:
            raise StvizError(f"cannot serve on {host} port {port}: {e.strerror or e}") from None


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "serve", help="edit a group motion in a web browser (the editor, server-rendered)",
        description="Serve the space-time editor as a web page: the same session, constraints, undo "
                    "and save as `stviz view`, rendered on this machine (no display needed) and "
                    "shown in any browser. It binds 127.0.0.1; any other --host needs a token, "
                    "printed in the URL (a request without it gets 403). Tabs on one server edit "
                    "one session. Ctrl-C stops (warning once when changes are unsaved). Needs "
                    "stviz[serve] (trame, trame-vtk, trame-vuetify, trame-pyvista).")
    add_scene_arguments(p)
    p.add_argument("--port", type=whole(0, 65535), default=8080, metavar="N",
                   help="the port (default 8080; 0: any free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="the address to bind (default 127.0.0.1, this machine only); any other "
                        "needs the token")
    p.add_argument("--token", default=None, metavar="T",
                   help="the token the URL must carry (default: generated for a host other than "
                        "127.0.0.1, localhost or ::1)")
    p.add_argument("--open", action="store_true", help="open the page in a browser")
    p.add_argument("--save-as", metavar="PATH", default=None,
                   help="save the edited scene here instead")
    p.add_argument("--size", type=_size, default=(960, 640), metavar="WxH",
                   help="the view's render size in pixels before the page sets it (default 960x640)")
    p.add_argument("--trace", metavar="FILE", default=None,
                   help="log the page's events and their handling times (JSON lines, as `stviz view "
                        "--trace`): a new file, or appended to a previous trace")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from solver.errors import StvizError
    from stviz.session import check_save_as
    from stviz.view import open_trace

    try:
        import trame  # noqa: F401
        import trame_pyvista  # noqa: F401
        import trame_vuetify  # noqa: F401
    except ImportError as e:
        raise StvizError(f"stviz serve needs the serve extra ({e.name} is missing): "
                         f"pip install 'stviz[serve]'") from None
    from stviz.serve import App, check_host

    check_host(args.host, args.token)             # a bad --token before anything is read
    _check_port(args.host, args.port)             # a port in use: before the (slow) solve
    if args.save_as is not None:
        check_save_as(args.save_as, args.scene)
    if args.trace is not None:
        open_trace(args.trace, check_only=True, inputs=(args.scene, args.edits, args.save_as))
    session = open_from_args(args, save_as=args.save_as, outputs=[args.trace] if args.trace else ())
    fh = open_trace(args.trace) if args.trace is not None else None

    def say(line):
        sys.stderr.write(f"stviz: {line}\n")
        sys.stderr.flush()

    def ready(url):
        print(f"stviz: serving {app.page.title} at {url}  (Ctrl-C stops)", flush=True)
        if args.open:
            import webbrowser
            webbrowser.open(url)

    app = App(session, host=args.host, port=args.port, token=args.token, trace=fh,
              size=args.size, time_scale=args.time_scale, colour=args.colour, log=say)
    try:
        return app.run(ready=ready)
    finally:
        if fh is not None:
            fh.close()
