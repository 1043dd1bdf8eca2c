"""The plain-YAML reader of sidecars (``cdof.loading.plain_yaml``) against PyYAML, the oracle:
where it reads a document, it reads what ``yaml.safe_load`` reads, value for value and type
for type; everything else is left to PyYAML."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from cdof.loading.plain_yaml import read_plain_mapping, read_yaml

ROOT = Path(__file__).resolve().parent.parent


def same(a, b) -> bool:
    """Equal, with the same types all the way down (True is not 1, 1.0 is not 1)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    if isinstance(a, float) and a != a:
        return b != b
    return a == b


def test_the_shipped_sidecars_read_as_pyyaml_reads_them():
    plain = 0
    for path in sorted((ROOT / "robots").glob("*.yaml")):
        text = path.read_text()
        got = read_plain_mapping(text)
        if got is not None:
            plain += 1
            assert same(got, yaml.safe_load(text)), path.name
        assert same(read_yaml(text, path.name), yaml.safe_load(text)), path.name
    assert plain >= 10  # most sidecars are plain key: value lines


@pytest.mark.parametrize("text", [
    "a: 017\n", "a: 0x1F\n", "a: 1_000\n", "a: 1:30\n", "a: 2001-12-14\n", "a: .inf\n", "a: yes\n", "a: Off\n",
    "a: null\n", "a: ~\n", "on: 1\n", "a:\n", "a: 'x'\n", "a: [1, 2]\n", "a:\n  - 1\n", "a: &x 1\n", "a: *x\n",
    "a: 1\na: 2\n", "a:\n    b: 1\n  c: 2\n", "a: b: c\n", "a:b\n", "\ta: 1\n", "a: 1\r\n", "---\na: 1\n", "",
    "# only a comment\n", "a: 1.5e5\n", "a: +1\n", "a: 0b11\n", "a: !!str 1\n", "a: |\n  x\n", "a: x#y\n",
])
def test_what_pyyaml_reads_otherwise_is_left_to_it(text):
    assert read_plain_mapping(text) is None


@pytest.mark.parametrize("text, value", [
    ("a: 3T\nb: -0.0\nc: 10\nd: true\n", {"a": "3T", "b": -0.0, "c": 10, "d": True}),
    ("x:\n  y:\n      z: 1.0e-5   # small\n  w: meshes/a.stl\n", {"x": {"y": {"z": 1e-5}, "w": "meshes/a.stl"}}),
    ("end_effectors.0.dof: 2T1R\n\n# c\nk: 1e5\n", {"end_effectors.0.dof": "2T1R", "k": "1e5"}),
])
def test_plain_documents(text, value):
    got = read_plain_mapping(text)
    assert same(got, value) and same(got, yaml.safe_load(text))


_SCALARS = st.one_of(
    st.sampled_from(["true", "false", "True", "yes", "no", "on", "Off", "null", "~", "0", "-0", "017", "0x1F",
                     "1_0", "1:30", "2001-12-14", ".inf", ".nan", "1.5", "-2.25", "1.0e-5", "1.5e5", "1e5", "3T",
                     "2T1R", "0T", "a.b", "a/b", "-a", "_x", "x-y", "+1", "0.", "1.", "'q'", "a b"]),
    st.from_regex(r"-?[0-9]{1,4}(\.[0-9]{1,3}([eE][-+]?[0-9]{1,2})?)?", fullmatch=True),
    st.from_regex(r"[A-Za-z0-9_.\-/+:~]{1,6}", fullmatch=True),
)
_KEYS = st.one_of(st.sampled_from(["a", "b", "on", "yes", "Null", "x.y", "_k", "k-1", "1k", "end_effector"]),
                  st.from_regex(r"[A-Za-z_][A-Za-z0-9_.\-]{0,5}", fullmatch=True))


@st.composite
def documents(draw, depth=0):
    lines = []
    indent = " " * draw(st.sampled_from([0, 2, 4])) if depth else ""
    for _ in range(draw(st.integers(1, 4))):
        key = draw(_KEYS)
        if depth < 3 and draw(st.booleans()) and draw(st.booleans()):
            lines.append(f"{indent}{key}:")
            lines += [indent + "  " + sub for sub in draw(documents(depth + 1))]
        else:
            comment = draw(st.sampled_from(["", "  # c", " #c", "#c"]))
            lines.append(f"{indent}{key}: {draw(_SCALARS)}{comment}")
        if draw(st.integers(0, 5)) == 0:
            lines.append(draw(st.sampled_from(["", "# note", "  # note"])))
    return lines


@settings(max_examples=400, deadline=None)
@given(documents())
def test_any_document_reads_as_pyyaml_or_is_left_to_it(lines):
    text = "\n".join(lines) + "\n"
    got = read_plain_mapping(text)
    if got is None:
        return
    assert same(got, yaml.safe_load(text)), text


def test_a_check_of_a_robot_with_a_plain_sidecar_does_not_import_pyyaml():
    code = ("import sys; from cdof.cli import main\n"
            "try:\n    main(['check', sys.argv[1]])\nexcept SystemExit:\n    pass\n"
            "print('yaml' in sys.modules, file=sys.stderr)")
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "robots" / "three_upu.urdf")],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.stderr.strip().splitlines()[-1] == "False", out.stderr
