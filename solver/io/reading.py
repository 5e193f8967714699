"""Reading input files within bounds, shared by every reader.

* Regular files only (a FIFO would block, a device never ends; the caller
  checks with solver.io.files.check_readable), gzip and xz undone by their
  magic bytes, streamed in blocks of whole lines (:class:`TextBlocks`) so a
  file of any size is read in bounded memory.
* Read limits (:func:`read_limits`): at most ``max_rows`` data rows
  (default :data:`MAX_ROWS`) and ``max_bytes`` decompressed bytes of a gzip or
  xz file (default :data:`MAX_BYTES`) per file, and lines of at most
  :data:`MAX_LINE` bytes, and at most ``max_rows`` + :data:`MAX_OTHER_LINES`
  lines in all (blank and comment lines count) and :data:`MAX_BLANK_BYTES` of
  blank lines; a file beyond them is refused
  naming the limit and how to raise it, after reading no more than the limit.  A ``progress``
  callback ``progress(name, done, total, unit)`` hears how far a read is.
"""
from __future__ import annotations

import contextlib
import contextvars
import gzip
import lzma
import os
import zlib
from dataclasses import dataclass, replace

import numpy as np

from ..errors import StvizError

#: First bytes of a gzip stream, an xz stream and an SQLite 3 database file.
GZIP_MAGIC = b"\x1f\x8b"
XZ_MAGIC = b"\xfd7zXZ\x00"
SQLITE_MAGIC = b"SQLite format 3\x00"

#: Default largest number of data rows one file may have (about 300 MB of CSV;
#: the rows of one file take ~40 bytes each in memory).
MAX_ROWS = 10_000_000
#: Default largest decompressed size (bytes) of a gzip or xz file: a 145 KB
#: gzip bomb inflates to 150 MB, a 4 MB one to 4 GB.
MAX_BYTES = 4 << 30
#: Longest line (bytes) a text reader accepts.
MAX_LINE = 1 << 20
#: Lines other than data rows (blank lines, comments, headers) a file may have
#: beyond ``max_rows``: a file of nothing but blank lines stops there.
MAX_OTHER_LINES = 1_000_000
#: Bytes of blank lines (whitespace only, in blocks of their own) a file may have.
MAX_BLANK_BYTES = 64 << 20
#: Bytes of decompressed text handed to a parser at a time.
BLOCK_BYTES = 8 << 20


@dataclass(frozen=True)
class ReadLimits:
    """Bounds of one read: max_rows data rows, max_bytes decompressed bytes (None:
    no bound), and progress(name, done, total, unit) or None."""
    max_rows: int | None = MAX_ROWS
    max_bytes: int | None = MAX_BYTES
    progress: object = None


_LIMITS = contextvars.ContextVar("stviz_read_limits", default=ReadLimits())
_KEEP = object()


def current_limits() -> ReadLimits:
    """The read limits in force (see :func:`read_limits`)."""
    return _LIMITS.get()


@contextlib.contextmanager
def read_limits(max_rows=_KEEP, max_bytes=_KEEP, progress=_KEEP):
    """Within the block, every read (read_motion, scene loading) uses these bounds
    instead of the defaults: ``max_rows`` / ``max_bytes`` an int or None (no
    bound), ``progress`` a callable ``progress(name, done, total, unit)`` (unit
    'bytes' of the file as stored, or 'rows' where the size is unknown).

    >>> with read_limits(max_rows=50_000_000) as limits:   # e.g. around load_scene(...)
    ...     limits.max_rows
    50000000
    """
    changes = {k: v for k, v in (("max_rows", max_rows), ("max_bytes", max_bytes),
                                 ("progress", progress)) if v is not _KEEP}
    for k in ("max_rows", "max_bytes"):
        v = changes.get(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise StvizError(f"{k} must be an integer >= 1 or None (no limit), got {v!r}")
    token = _LIMITS.set(replace(_LIMITS.get(), **changes))
    try:
        yield _LIMITS.get()
    finally:
        _LIMITS.reset(token)


def too_many_rows(name, limit, line) -> StvizError:
    """The refusal of row limit+1 at `line` (a line number, or a str: "row 12")."""
    at = line if isinstance(line, str) else f"line {line}"
    return StvizError(f"{name}: more than {limit} data rows (at {at}); the limit guards "
                      f"against runaway files: pass max_rows= to read_motion, or --max-rows N "
                      f"(0: no limit) on the command line")


def read_text(path, name, limits: ReadLimits | None = None) -> str:
    """The file's text (UTF-8, BOM dropped, newlines kept); gzip or xz is undone
    first, within the read limits (whole text in memory: for small files)."""
    return "".join(text for _, text in TextBlocks(path, name, limits).texts())


def read_bytes(path, name, limits: ReadLimits | None = None) -> bytes:
    """The whole file (gzip or xz undone; for formats parsed whole, such as JSON):
    at most ``limits.max_bytes`` bytes whether compressed or not, no line limit."""
    blocks = TextBlocks(path, name, limits)
    limit = blocks.limits.max_bytes
    parts, size = [], 0
    for piece in blocks._chunks():
        size += len(piece)
        if limit is not None and size > limit:
            raise StvizError(f"{name}: more than {limit} bytes; the limit guards against runaway "
                             f"files: pass max_bytes= to read_motion, or --max-bytes N (0: no "
                             f"limit) on the command line")
        parts.append(piece)
    return b"".join(parts)


class TextBlocks:
    """The text of a file as blocks of whole lines, read in bounded memory.

    Iterating gives ``(line, data)``: ``data`` is bytes of one or more whole
    lines (UTF-8 checked, BOM dropped; the last line may lack its newline) and
    ``line`` the 1-based number of its first line.  gzip and xz are undone by
    their magic bytes, at most ``limits.max_bytes`` of decompressed data; a
    line longer than MAX_LINE bytes is refused; ``limits.progress`` hears the
    bytes of the stored file read so far.  With ``quotes``, a block never ends
    inside a double-quoted field (CSV).  Line ends \\n, \\r\\n and a bare \\r
    are all one newline (b"\\n" in the blocks).
    """

    def __init__(self, path, name, limits: ReadLimits | None = None, quotes=False,
                 block_bytes=BLOCK_BYTES):
        self.path, self.name = path, name
        self.limits = limits or current_limits()
        self.quotes = quotes
        self.block_bytes = block_bytes
        self.total = None
        self.packed = None
        self.blank = 0

    def _open(self):
        try:
            raw = open(self.path, "rb")
        except OSError as exc:
            raise StvizError(f"{self.name}: cannot read: {exc.strerror or exc}") from exc
        try:
            self.total = os.fstat(raw.fileno()).st_size
            head = raw.read(len(XZ_MAGIC))
            raw.seek(0)
        except OSError as exc:
            raw.close()
            raise StvizError(f"{self.name}: cannot read: {exc.strerror or exc}") from exc
        if head.startswith(GZIP_MAGIC):
            self.packed = "gzip"
            return raw, gzip.GzipFile(fileobj=raw, mode="rb")
        if head.startswith(XZ_MAGIC):
            self.packed = "xz"
            return raw, lzma.LZMAFile(raw, mode="rb")
        return raw, raw

    def _chunks(self):
        """Decompressed bytes in pieces, within max_bytes."""
        raw, stream = self._open()
        limit = self.limits.max_bytes if self.packed else None
        progress = self.limits.progress
        done = 0
        try:
            while True:
                try:
                    piece = stream.read(self.block_bytes)
                except (OSError, EOFError, ValueError, zlib.error, lzma.LZMAError) as exc:
                    if self.packed:
                        raise StvizError(f"{self.name}: corrupt {self.packed} data: {exc}") from exc
                    raise StvizError(f"{self.name}: cannot read: {getattr(exc, 'strerror', None) or exc}") from exc
                if not piece:
                    break
                done += len(piece)
                if limit is not None and done > limit:
                    raise StvizError(
                        f"{self.name}: more than {limit} bytes of decompressed {self.packed} data "
                        f"(the file has {self.total}); the limit guards against decompression "
                        f"bombs: pass max_bytes= to read_motion, or --max-bytes N (0: no limit) "
                        f"on the command line")
                if progress is not None:
                    try:
                        at = raw.tell()
                    except (OSError, ValueError):
                        at = self.total
                    progress(self.name, min(at, self.total), self.total, "bytes")
                yield piece
        finally:
            stream.close()
            raw.close()

    def __iter__(self):
        line = 1
        carry = b""
        first = True
        held = b""                               # a trailing CR: maybe half a CRLF
        inside = False                           # (quotes) the piece starts inside a quoted field
        max_lines = self.max_lines()
        for piece in self._chunks():
            if first:
                if piece.startswith(b"\xef\xbb\xbf"):
                    piece = piece[3:]
                first = False
            if held:
                piece, held = held + piece, b""
            if b"\r" in piece and piece.endswith(b"\r"):
                piece, held = piece[:-1], b"\r"
            if self.quotes and (inside or b'"' in piece):
                piece, inside = _newlines_outside_quotes(piece, inside)
            elif b"\r" in piece:
                piece = piece.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
            buf = carry + piece if carry else piece
            cut = self._cut(buf)
            if cut < 0:
                if len(buf) > MAX_LINE:
                    raise StvizError(f"{self.name}: line {line} is longer than {MAX_LINE} bytes"
                                     + (" (an unclosed quote?)" if self.quotes and b'"' in buf else "")
                                     + "; not a trajectory file")
                carry = buf
                continue
            block, carry = buf[:cut + 1], buf[cut + 1:]
            if len(carry) > MAX_LINE:
                at = line + block.count(b"\n")
                raise StvizError(f"{self.name}: line {at} is longer than {MAX_LINE} bytes; "
                                 f"not a trajectory file")
            self._check_utf8(block, line)
            yield from self._within(line, block, max_lines)
            line += block.count(b"\n")
        carry += b"\n" if held else b""
        if carry:
            self._check_utf8(carry, line)
            yield from self._within(line, carry, max_lines)

    def _within(self, line, block, max_lines):
        """The block, or the part of it within max_lines and then the refusal (so a
        reader meets its row limit first when the rows are dense)."""
        if max_lines is None or line - 1 + block.count(b"\n") <= max_lines:
            if block.isspace():                       # blank lines: not handed on, but bounded
                self.blank += len(block)
                if self.blank > MAX_BLANK_BYTES:
                    raise StvizError(f"{self.name}: more than {MAX_BLANK_BYTES} bytes of blank "
                                     f"lines (by line {line}); not a trajectory file")
                return
            yield line, block
            return
        keep = max_lines - line + 1                   # lines of this block still allowed
        if keep > 0:
            ends = np.flatnonzero(np.frombuffer(block, np.uint8) == 10)
            yield line, block[:int(ends[keep - 1]) + 1]
        raise self.too_many_lines(max_lines)

    def max_lines(self):
        """Most lines a file may have (blank and comment lines count): max_rows data
        rows plus MAX_OTHER_LINES others; None without a row limit."""
        rows = self.limits.max_rows
        return None if rows is None else rows + MAX_OTHER_LINES

    def too_many_lines(self, max_lines) -> StvizError:
        return StvizError(
            f"{self.name}: more than {max_lines} lines (max_rows = {self.limits.max_rows} data "
            f"rows plus {MAX_OTHER_LINES} blank, comment or header lines); the limit guards "
            f"against runaway files: pass max_rows= to read_motion, or --max-rows N (0: no "
            f"limit) on the command line")

    def _cut(self, buf) -> int:
        """Index of the newline that ends the last whole line to hand on (-1: none)."""
        cut = buf.rfind(b"\n")
        if not self.quotes or cut < 0 or b'"' not in buf:
            return cut
        # a block must hold an even number of quotes: end it at a newline outside a field
        while cut >= 0 and buf.count(b'"', 0, cut) % 2:
            cut = buf.rfind(b"\n", 0, cut)
        return cut

    def _check_utf8(self, block, line):
        try:
            block.decode("utf-8")
        except UnicodeDecodeError as exc:
            where = " of the decompressed data" if self.packed else ""
            at = line + block.count(b"\n", 0, exc.start)
            raise StvizError(f"{self.name}: not a UTF-8 text file ({exc.reason} on line "
                             f"{at}{where})") from None

    def texts(self):
        """(line, str) blocks."""
        for line, block in self:
            yield line, block.decode("utf-8")


def _newlines_outside_quotes(piece, inside):
    """`piece` with \r\n and \r made \n outside double-quoted fields (inside one a
    \r is part of the value: an id "cr\rx"), and whether it ends inside one."""
    parts = piece.split(b'"')
    for i in range(1 if inside else 0, len(parts), 2):
        if b"\r" in parts[i]:
            parts[i] = parts[i].replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return b'"'.join(parts), inside ^ bool((len(parts) - 1) % 2)


def peek(path, name, n) -> bytes:
    """The first ``n`` bytes of the file (fewer if it is shorter)."""
    try:
        with open(path, "rb") as fh:
            return fh.read(n)
    except OSError as exc:
        raise StvizError(f"{name}: cannot read: {exc.strerror or exc}") from exc
