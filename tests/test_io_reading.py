"""solver.io.reading: the read limits hold within their block only, a
compressed file is undone whatever its name, and no read goes past a limit."""
import gzip
import lzma

import pytest

from solver.errors import StvizError
from solver.io.reading import (MAX_ROWS, TextBlocks, current_limits, peek, read_bytes,
                               read_limits, read_text)


def test_the_limits_hold_within_the_block_and_are_restored_after():
    assert current_limits().max_rows == MAX_ROWS
    with read_limits(max_rows=7, max_bytes=None) as lim:
        assert (current_limits().max_rows, current_limits().max_bytes) == (7, None) == \
            (lim.max_rows, lim.max_bytes)
        with read_limits(max_rows=3):
            assert current_limits().max_rows == 3 and current_limits().max_bytes is None
        assert current_limits().max_rows == 7
    assert current_limits().max_rows == MAX_ROWS
    for bad in (0, -1, True, 2.5, "9"):
        with pytest.raises(StvizError, match="max_rows must be an integer"):
            with read_limits(max_rows=bad):
                pass
    assert current_limits().max_rows == MAX_ROWS


@pytest.mark.parametrize("pack", [gzip.compress, lzma.compress, lambda b: b])
def test_compression_is_undone_by_its_magic_bytes_not_its_name(tmp_path, pack):
    text = "frame,agent,x,y\r\n0,1,0.5,2\n" * 3
    p = tmp_path / "plain.txt"                    # the name says nothing
    p.write_bytes(pack(("\ufeff" + text).encode()))
    assert read_text(p, "f") == text.replace("\r\n", "\n")     # BOM dropped, \r\n made \n
    assert read_bytes(p, "f").endswith(b"0.5,2\n")


def test_a_compressed_file_beyond_max_bytes_is_refused(tmp_path):
    p = tmp_path / "bomb.gz"
    p.write_bytes(gzip.compress(b"0" * 100_000))
    with read_limits(max_bytes=10_000):
        with pytest.raises(StvizError, match="more than 10000 bytes"):
            read_bytes(p, "bomb")
        with pytest.raises(StvizError, match="10000"):
            list(TextBlocks(p, "bomb").texts())


def test_peek_reads_at_most_n_bytes(tmp_path):
    p = tmp_path / "f"
    p.write_bytes(b"abcdef")
    assert peek(p, "f", 3) == b"abc" and peek(p, "f", 99) == b"abcdef"
    with pytest.raises(StvizError, match="cannot read"):
        peek(tmp_path / "missing", "missing", 3)
