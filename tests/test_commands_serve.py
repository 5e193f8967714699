"""stviz/commands/serve.py: the serve command's own checks (size and port)."""
import socket

import pytest

from solver.errors import StvizError
from stviz.commands import serve


@pytest.mark.parametrize("text, want", [("960x640", (960, 640)), ("200X150", (200, 150)),
                                        ("4096x4096", (4096, 4096))])
def test_size_reads_width_by_height(text, want):
    assert serve._size(text) == want


@pytest.mark.parametrize("text", ["199x640", "960x149", "4097x100", "wide", "10", "1x2x3", ""])
def test_a_bad_size_names_the_option(text):
    with pytest.raises(StvizError, match="--size"):
        serve._size(text)


def test_a_port_in_use_is_refused_and_a_free_one_is_not():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(StvizError, match=f"port {port}"):
            serve._check_port("127.0.0.1", port)
    serve._check_port("127.0.0.1", port)          # closed again: free
    serve._check_port("127.0.0.1", 0)             # 0: any free port, never refused


def test_an_unknown_host_names_the_option():
    with pytest.raises(StvizError, match="--host"):
        serve._check_port("no-such-host.invalid", 8080)
