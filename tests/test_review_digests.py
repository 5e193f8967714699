"""stviz.review.cache.file_sha keeps the digests of files it hashed: a file
unchanged since is not read again (a review of many copies hashes a source
once), and a rewrite -- the same size, even within the file system's clock
tick, or an old file's stamps restored -- gives the new bytes' digest."""
import hashlib
import os

from stviz.review import cache


def test_a_kept_digest_is_used_only_while_the_file_is_unchanged(tmp_path, monkeypatch):
    f = tmp_path / "src.csv"
    f.write_bytes(b"a" * 100)
    monkeypatch.setattr(cache, "RACY_NS", -10**18)   # as if long unchanged: its digest is kept
    first = cache.file_sha(f)
    assert first == hashlib.sha256(b"a" * 100).hexdigest()
    reads = []
    real_open = open
    monkeypatch.setattr("builtins.open", lambda *a, **k: reads.append(a[0]) or real_open(*a, **k))
    assert cache.file_sha(f) == first and reads == []                 # not read again
    monkeypatch.setattr("builtins.open", real_open)
    f.write_bytes(b"b" * 100)                        # the same size, another mtime
    os.utime(f, ns=(10**9, 10**9))
    assert cache.file_sha(f) == hashlib.sha256(b"b" * 100).hexdigest()


def test_a_file_changed_just_now_is_hashed_every_time(tmp_path):
    f = tmp_path / "fresh.csv"
    f.write_bytes(b"x" * 10)
    assert cache.file_sha(f) == hashlib.sha256(b"x" * 10).hexdigest()
    st = os.stat(f)
    f.write_bytes(b"y" * 10)
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))   # the same mtime as the first bytes
    assert cache.file_sha(f) == hashlib.sha256(b"y" * 10).hexdigest()
    assert cache.file_sha(tmp_path / "missing") is None and cache.file_sha(tmp_path) is None
