"""Who may reach `stviz serve`: 127.0.0.1 needs no token; any other host (here
127.0.0.2, still this machine's loopback) gets a token printed in the URL, and
every request without it -- the page, its scripts, the websocket, a wrong or
longer token -- gets 403.  The command's bad options are one line and exit 2."""
from __future__ import annotations

import http.client
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from serve_common import ARGS, CHROMIUM, copy_scene, playwright_or_skip

ROOT = Path(__file__).resolve().parent.parent


def test_check_host():
    from solver.errors import StvizError
    from stviz.serve import check_host
    assert check_host("127.0.0.1", None) == ("127.0.0.1", None)
    assert check_host("localhost", None) == ("localhost", None)
    for other in ("127.0.0.2", "0.0.0.0", "::", "example.org"):
        host, token = check_host(other, None)
        assert host == other and token and len(token) >= 16
    assert check_host("127.0.0.2", None)[1] != check_host("127.0.0.2", None)[1]   # fresh each time
    assert check_host("127.0.0.1", "a" * 20) == ("127.0.0.1", "a" * 20)           # kept when given
    for bad in ("short", "x" * 15, "a" * 20 + " ", "a" * 20 + "&b=1", "a" * 20 + "\n"):
        with pytest.raises(StvizError, match="--token"):
            check_host("0.0.0.0", bad)
    with pytest.raises(StvizError, match="--host"):
        check_host("  ", None)


@pytest.mark.parametrize("args, said", [
    (["--port", "70000"], "--port"),
    (["--port", "-1"], "--port"),
    (["--token", "abc"], "--token"),
    (["--size", "10x10"], "--size"),
    (["--size", "wide"], "--size"),
])
def test_bad_options_are_one_line(tmp_path, capsys, args, said):
    from stviz.cli import main
    scene = copy_scene(tmp_path)
    assert main(["serve", str(scene), *args]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and said in lines[0] and "Traceback" not in err


def test_a_missing_scene_is_one_line(tmp_path, capsys):
    from stviz.cli import main
    assert main(["serve", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "nope.toml" in err


def test_the_trace_is_never_written_over_an_input(tmp_path, capsys):
    from stviz.cli import main
    scene = copy_scene(tmp_path)
    before = scene.read_bytes()
    assert main(["serve", str(scene), "--trace", str(scene)]) == 2
    assert scene.read_bytes() == before and "trace" in capsys.readouterr().err


class Served:
    """`stviz serve` in a child process; its URL from what it prints."""

    def __init__(self, scene, *args):
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        self.proc = subprocess.Popen([sys.executable, "-m", "stviz", "serve", str(scene), "--port", "0",
                                      *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, env=env, stdin=subprocess.DEVNULL)
        end = time.monotonic() + 120
        self.url = None
        while time.monotonic() < end and self.url is None:
            line = self.proc.stdout.readline()
            if not line and self.proc.poll() is not None:
                break
            m = re.search(r"(http://\S+)", line)
            self.url = m[1] if m else None
        assert self.url, f"no URL printed: {self.proc.stderr.read() if self.proc.poll() is not None else ''}"
        m = re.match(r"http://([^:/]+|\[[^]]+\]):(\d+)/(?:\?token=(\S+))?", self.url)
        self.host, self.port, self.token = m[1], int(m[2]), m[3]

    def get(self, path, headers=None):
        c = http.client.HTTPConnection(self.host, self.port, timeout=30)
        c.request("GET", path, headers=headers or {})
        r = c.getresponse()
        body = r.read()
        c.close()
        return r.status, dict(r.getheaders()), body

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        return self.proc.returncode


WS = {"Connection": "Upgrade", "Upgrade": "websocket", "Sec-WebSocket-Version": "13",
      "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="}


def test_another_host_needs_the_token(tmp_path, rendering):
    playwright_or_skip()
    scene = copy_scene(tmp_path)
    s = Served(scene, "--host", "127.0.0.2")
    try:
        assert s.host == "127.0.0.2" and s.token and len(s.token) >= 16
        for path in ("/", "/index.html", "/vue.global.js", "/ws", f"/?token={s.token}x",
                     f"/?token={s.token[:-1]}", "/?token=", f"/index.html?tok={s.token}"):
            status, _, body = s.get(path)
            assert status == 403, (path, status)
            assert b"<html" not in body.lower()
        status, _, _ = s.get("/ws", WS)
        assert status == 403
        status, _, _ = s.get("/ws", {**WS, "Cookie": "stviz_token=nope"})
        assert status == 403
        # the token in the URL: the page, and a cookie its own requests carry
        status, headers, _ = s.get(f"/?token={s.token}")
        assert status in (200, 302)
        cookie = headers.get("Set-Cookie", "")
        assert f"stviz_token={s.token}" in cookie and "HttpOnly" in cookie
        status, _, body = s.get("/index.html", {"Cookie": f"stviz_token={s.token}"})
        assert status == 200 and b"<html" in body.lower()
        # no path from the browser reaches the file system
        for path in ("/../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
                     f"/{scene.name}", "/motions/fig3.csv.gz"):
            status, _, body = s.get(path, {"Cookie": f"stviz_token={s.token}"})
            assert status in (403, 404), (path, status)
            assert b"root:" not in body
        # a real browser: 403 without the token, the editor with it
        from playwright.sync_api import sync_playwright
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            try:
                page = b.new_page()
                r = page.goto(f"http://{s.host}:{s.port}/")
                assert r.status == 403
                page.goto(s.url)
                page.wait_for_function("window.stviz && window.stviz.ready", timeout=90_000)
                assert page.locator(".stviz-constraint").count() == 6
            finally:
                b.close()
    finally:
        code = s.stop()
    assert code == 0


def test_local_host_serves_without_a_token_and_ctrl_c_stops(tmp_path, rendering):
    playwright_or_skip()
    scene = copy_scene(tmp_path)
    s = Served(scene)
    try:
        assert s.host == "127.0.0.1" and s.token is None
        status, _, body = s.get("/index.html")
        assert status == 200 and b"<html" in body.lower()
    finally:
        code = s.stop()
    assert code == 0                     # nothing unsaved: the first Ctrl-C stops


def test_a_port_in_use_is_one_line_before_anything_is_solved(tmp_path, capsys):
    playwright_or_skip()
    import socket

    from stviz.cli import main
    scene = copy_scene(tmp_path)
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(1)
    try:
        assert main(["serve", str(scene), "--port", str(sock.getsockname()[1])]) == 2
    finally:
        sock.close()
    err = capsys.readouterr().err
    assert "cannot serve" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
