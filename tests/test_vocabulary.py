"""One vocabulary (issue 18): the words solver/ and stviz/ show a person mean
one thing each.  Every string literal and docstring of the two packages
(f-string text included; read with ast, so code names and comments are not
scanned) is searched for the retired words:

* "agent" / "agents": a person is an *individual*; "agent" stays only where a
  file format spells it (the scene key ``agent = ...``, the clip key
  ``agents = [...]``, the CSV column ``frame,agent,x,y``, the USD/VTK array
  names ``agent_id`` / ``agentName`` / ``agent_index``, the USD prim
  ``/World/Crowd/Agents``);
* "edits": the layers are compose, constraints and post; "edits" stays only
  for the older formats still read (the ``[[edits]]`` list, the review entry's
  ``edits = [...]``, the ``NAME.edits.json`` file of format "stviz-edits" and
  its ``--edits`` option).

A use outside those contexts fails with the file, line and text, so the
vocabulary cannot drift back.  ALLOWED below lists the few exact texts that
keep the word for a stated reason.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("solver", "stviz")

AGENT = re.compile(r"\bagents?\b", re.IGNORECASE)
EDITS = re.compile(r"\bedits\b", re.IGNORECASE)

#: Contexts in which the word names a file format's key, column or prim.
AGENT_FORMAT = [
    r"""[`'"]{1,2}agents?[`'"]{1,2}""",      # a quoted key: 'agent', "agents", `agent`, ``agent``
    r"\bagents? = ",                          # a scene-file line: agent = 3, agents = [1, 2]
    r"\bagent = \\?\"all\\?\"",
    r"frame, ?agent, ?x, ?y",                 # the CSV header
    r"Crowd/Agents",                          # the USD PointInstancer prim
    r"\bagent_(id|index|radius)\b|\bagentName\b",
    r"^\{\} agents?(\[\{\}\])?$",         # a message naming the key after its place: "{where} agent"
]
EDITS_LEGACY = [
    r"\[\[edits\]\]",                          # the older single list of a scene file
    r"""[`'"]{1,2}edits[`'"]{1,2}""",          # its key, the review entry's key, the JSON key
    r"\bedits = \[",                           # the review entry's override
    r"\bedits\[",                              # an entry of that list in a message: edits[3]
    r"\bedits file\b",                         # the older JSON file (format stviz-edits)
    r"\.edits\.json\b|\bstviz-edits\b|--edits\b",
]

#: Exact (file, text) pairs allowed to keep a retired word, with the reason.
ALLOWED = {
    # the header line of the names block in PedPy text files stviz writes: a file
    # format (files already written carry it, and the reader looks for it)
    ("solver/io/pedpy_txt.py", "# agent names (id name):"),
    ("solver/io/pedpy_txt.py", "``# agent names`` block"),
}


def _texts(path: Path):
    """(line, text) of every string literal and docstring in `path`; an
    f-string's literal parts are joined so a phrase split by {...} still reads."""
    tree = ast.parse(path.read_text("utf-8"), str(path))
    parts = {id(v) for n in ast.walk(tree) if isinstance(n, ast.JoinedStr) for v in n.values}
    for node in ast.walk(tree):
        if id(node) in parts:
            continue                       # read with its f-string
        if isinstance(node, ast.JoinedStr):
            text = "".join(v.value if isinstance(v, ast.Constant) and isinstance(v.value, str)
                           else "{}" for v in node.values)
            yield node.lineno, text
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            yield node.lineno, node.value


def _bare_key(text: str, word: str) -> bool:
    """A string that is only the key itself (op["agent"], doc["edits"])."""
    return text.strip().lower() in (word, word + "s") if word == "agent" else text.strip() == word


def _strays(word_re, allowed_contexts, word):
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            for line, text in _texts(path):
                if _bare_key(text, word):
                    continue
                masked = text
                for pat in allowed_contexts:
                    masked = re.sub(pat, lambda m: "_" * len(m.group(0)), masked)
                for m in word_re.finditer(masked):
                    snippet = text[max(0, m.start() - 40):m.end() + 40].replace("\n", " ")
                    if not any(f == rel and a in text for f, a in ALLOWED):
                        out.append(f"{rel}:{line}: ...{snippet}...")
    return out


def test_no_agent_outside_the_formats_that_spell_it():
    strays = _strays(AGENT, AGENT_FORMAT, "agent")
    assert not strays, "say 'individual':\n" + "\n".join(strays)


def test_no_edits_outside_the_older_formats():
    strays = _strays(EDITS, EDITS_LEGACY, "edits")
    assert not strays, "say compose / constraints / post:\n" + "\n".join(strays)


@pytest.mark.parametrize("text, word, caught", [
    ("pin of agent 3 at plane 5", "agent", True),
    ("pin of individual 3 at plane 5", "agent", False),
    ("agent = 3                  # an id", "agent", False),
    ("Agents are ids", "agent", True),
    ("write CSV frame,agent,x,y", "agent", False),
    ("saved 4 edits to x.toml", "edits", True),
    ("an older single [[edits]] list", "edits", False),
    ("not an edits file of stviz", "edits", False),
    ("bad.json: edits[2]: unknown op", "edits", False),
])
def test_the_scanner_tells_a_retired_word_from_a_format_name(text, word, caught):
    """The contexts mask only the format names: the retired word in prose is caught."""
    word_re, ctx = (AGENT, AGENT_FORMAT) if word == "agent" else (EDITS, EDITS_LEGACY)
    masked = text
    for pat in ctx:
        masked = re.sub(pat, lambda m: "_" * len(m.group(0)), masked)
    assert bool(word_re.search(masked)) is caught


def test_n_individuals_is_the_documented_count_and_n_agents_its_older_name():
    from solver.dev.synth import marching_group
    m = marching_group(7, 5, fps=10)
    assert m.n_individuals == m.n_agents == 7 == m.positions.shape[1]
    assert "individual" in type(m).n_individuals.__doc__


def test_scene_lists_its_layers_as_operations_not_edits():
    from solver.scene.schema import Scene
    assert isinstance(Scene.__dict__.get("operations"), property)
    assert "edits" not in Scene.__dict__
