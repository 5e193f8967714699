"""solver.scene.document, scene files on disk: an older file's [[edits]] list
is saved as the three sections with nothing lost, and a file too large or not
UTF-8 is refused naming it."""
import pytest

from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.io import write_csv
from solver.scene.document import load_scene, read_text, save_scene

OLD = """# an older scene: one list
[scene]
name = "old"
fps = 30

[[clips]]
source = "rows.csv"

[[edits]]
op = "pin"   # keep me
agent = 1
sample = 0

[[edits]]
op = "collisions"

[[edits]]
op = "rename"
clip = "clip1"
name = "walk"
"""


def test_an_older_list_is_saved_as_the_three_sections(tmp_path):
    write_csv(two_rows(), tmp_path / "rows.csv")
    (tmp_path / "old.toml").write_text(OLD)
    s = load_scene(tmp_path / "old.toml")
    out = save_scene(s, tmp_path / "new.toml")
    text = out.read_text()
    assert "[[edits]]" not in text and "# keep me" in text
    again = load_scene(out)
    assert (again.compose, again.constraints, again.post) == (s.compose, s.constraints, s.post)
    assert [op["op"] for op in again.operations] == ["rename", "pin", "collisions"]
    assert (tmp_path / "old.toml").read_text() == OLD           # the input is not rewritten


def test_a_large_or_non_utf8_file_is_refused_naming_it(tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * 2048)
    with pytest.raises(StvizError, match="big.toml.*larger than"):
        read_text(big, limit=1024)
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"name = '\xff'")
    with pytest.raises(StvizError, match="bad.toml: not a UTF-8"):
        load_scene(bad)
