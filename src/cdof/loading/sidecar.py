"""The sidecar YAML: loops, actuation, end-effectors and expectations beside a URDF.

Two dialects, recognised by their keys (they may be mixed in one file, except
that ``name_mot`` and ``actuated`` exclude each other):

* Gepetto example-parallel-robots: ``closed_loop`` (pairs of frame names that
  must coincide), ``type`` (``6d`` -> loop type ``fixed``, ``3d`` -> ``spherical``,
  per pair, case-insensitive; all ``6d`` when absent), ``name_mot`` (actuated
  joints), ``joint_name`` + ``joint_type`` (retype URDF joints as ``SPHERICAL``,
  ``UJOINT_AB`` or ``FIXED``). A frame name is a link name or a joint name; a
  joint's frame is its child link's frame, so the loop origin is the identity.
  Generated loop names: ``closed_loop_<i>``, ``i`` = 1-based position in ``closed_loop``.
* cdof's own: ``loops`` (mappings with the fields of the inline ``<loop>``:
  ``name``, ``type``, ``predecessor``/``successor`` (also ``sucessor``) as
  ``{name, origin: {xyz, rpy}}`` or a bare link name, ``axis``, ``axis2``),
  ``end_effector`` (a link name or a list), ``actuated`` (joint names) and
  ``expect`` (key -> value, kept as text: ``true`` / ``1`` / ``0.5``).
  A loop without ``name`` is called ``loop_<i>`` (1-based position in ``loops``).

Vectors are YAML lists or URDF-style strings (``"0 0.3 0"``); lengths in metres,
angles in radians.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import InputError, did_you_mean
from ..mechanism_spec import LOOP_CONSTRAINT_COUNT
from .expand import GEPETTO_RETYPES
from .loops import LoopFields, identity_origin
from .problems import Problems
from .transforms import make_transform
from .vectors import BadValue, vector_from_yaml

GEPETTO_KEYS = ("closed_loop", "type", "name_mot", "joint_name", "joint_type")
CDOF_KEYS = ("loops", "end_effector", "actuated", "expect")
KNOWN_KEYS = CDOF_KEYS + GEPETTO_KEYS

LOOP_KEYS = ("name", "type", "predecessor", "successor", "sucessor", "axis", "axis2")
END_KEYS = ("name", "origin")
ORIGIN_KEYS = ("xyz", "rpy")

#: Gepetto constraint types -> cdof loop types.
GEPETTO_LOOP_TYPES = {"6d": "fixed", "3d": "spherical"}


@dataclass
class GepettoPair:
    """One ``closed_loop`` entry: two frame names (resolved to links later)."""

    index: int  # 1-based
    frame_a: str
    frame_b: str
    loop_type: str  # cdof loop type
    where: str
    source: str


@dataclass
class Retype:
    """One ``joint_name`` / ``joint_type`` entry."""

    joint: str
    kind: str  # one of expand.GEPETTO_RETYPES
    where: str


@dataclass
class Sidecar:
    """What a sidecar says, syntax-checked but with names not yet resolved.

    Attributes:
        label: the file name used in messages.
        loops: cdof ``loops`` entries.
        pairs: Gepetto ``closed_loop`` entries.
        retypes: Gepetto ``joint_name``/``joint_type`` entries.
        actuated: joint names, or None when the sidecar says nothing about actuation.
        actuated_where: the key they came from, for messages (``"<label>: name_mot"``).
        end_effectors: link names, or None when absent.
        expect: key -> value text.
        notes: things the report should mention.
    """

    label: str
    loops: list[LoopFields] = field(default_factory=list)
    pairs: list[GepettoPair] = field(default_factory=list)
    retypes: list[Retype] = field(default_factory=list)
    actuated: tuple[str, ...] | None = None
    actuated_where: str = ""
    end_effectors: tuple[str, ...] | None = None
    expect: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def find_sidecar(urdf_path: str | os.PathLike) -> str | None:
    """The sidecar found beside a URDF: ``<stem>.yaml``, else ``robot.yaml``, in its folder; or None."""
    path = os.fspath(urdf_path)
    folder = os.path.dirname(path)
    stem = os.path.splitext(os.path.basename(path))[0]
    for name in (f"{stem}.yaml", "robot.yaml"):
        candidate = os.path.join(folder, name)
        if os.path.isfile(candidate):
            return candidate
    return None


def read_sidecar(data: bytes | str, label: str, problems: Problems) -> Sidecar | None:
    """Parse and syntax-check a sidecar; None when it is not usable (problem recorded)."""
    from .plain_yaml import read_yaml  # PyYAML only for a sidecar beyond plain key: value lines

    try:
        doc = read_yaml(data, label)
    except InputError as exc:
        problems.add(exc)
        return None
    known = ", ".join(KNOWN_KEYS)
    if doc is None:
        problems.add(f"{label}: empty; expected a mapping with some of the keys {known}")
        return None
    if not isinstance(doc, dict):
        problems.add(f"{label}: expected a mapping (key: value lines) at the top level, got a {_kind(doc)}; known keys: {known}")
        return None
    sc = Sidecar(label)
    for key in doc:
        if key not in KNOWN_KEYS:
            hint = did_you_mean(str(key), list(KNOWN_KEYS))
            hint_text = f" (did you mean '{hint}'?)" if hint else ""
            problems.add(f"{label}: unknown key '{key}'{hint_text}; known keys: {known}")
    if "name_mot" in doc and "actuated" in doc:
        problems.add(f"{label}: both 'name_mot' and 'actuated' give the actuated joints; keep one")
    _read_gepetto(doc, sc, problems)
    _read_cdof(doc, sc, problems)
    return sc


# --------------------------------------------------------------------------- Gepetto


def _read_gepetto(doc: Mapping[str, Any], sc: Sidecar, problems: Problems) -> None:
    label = sc.label
    if "type" in doc and "closed_loop" not in doc:
        problems.add(f"{label}: 'type' is given without 'closed_loop'")
    if "closed_loop" in doc:
        pairs = doc["closed_loop"]
        if not isinstance(pairs, list) or not all(_is_pair(p) for p in pairs):
            problems.add(f"{label}: closed_loop: expected a list of [frameA, frameB] pairs of names, got {pairs!r}")
            pairs = []
        types = doc.get("type")
        if types is None:
            types = ["6d"] * len(pairs)
            if pairs:
                sc.notes.append(f"{label}: no 'type' given for closed_loop: every pair is taken as '6d' (fixed)")
        elif isinstance(types, str):
            types = [types] * len(pairs)
        if not isinstance(types, list) or not all(isinstance(t, str) for t in types):
            problems.add(f"{label}: type: expected a list of '6d' or '3d', got {types!r}")
            types = ["6d"] * len(pairs)
        elif len(types) != len(pairs):
            problems.add(
                f"{label}: closed_loop has {_count(len(pairs), 'pair')} but type has {_count(len(types), 'entry', 'entries')}; "
                "give one type per pair"
            )
            types = (types + ["6d"] * len(pairs))[: len(pairs)]
        for i, (pair, t) in enumerate(zip(pairs, types), start=1):
            element = f"closed_loop entry {i} ('{pair[0]}', '{pair[1]}')"
            ltype = GEPETTO_LOOP_TYPES.get(t.strip().lower())
            if ltype is None:
                problems.add(f"{label}: {element}: unknown type '{t}'; valid: 6d (the frames coincide), 3d (their origins coincide)")
                continue
            sc.pairs.append(GepettoPair(i, pair[0], pair[1], ltype, f"{label}: {element}", f"{label} {element}"))
    if "name_mot" in doc:
        names = _names(doc["name_mot"], f"{label}: name_mot", problems)
        if names is not None:
            sc.actuated, sc.actuated_where = names, f"{label}: name_mot"
    if ("joint_name" in doc) != ("joint_type" in doc):
        problems.add(f"{label}: 'joint_name' and 'joint_type' go together (one type per joint); give both")
    elif "joint_name" in doc:
        names = _names(doc["joint_name"], f"{label}: joint_name", problems, dedupe=False)
        kinds = _names(doc["joint_type"], f"{label}: joint_type", problems, dedupe=False)
        if names is not None and kinds is not None:
            if len(names) != len(kinds):
                problems.add(
                    f"{label}: joint_name has {_count(len(names), 'entry', 'entries')} but joint_type has "
                    f"{_count(len(kinds), 'entry', 'entries')}; give one type per joint"
                )
            for name, kind in zip(names, kinds):
                where = f"{label}: joint_type of '{name}'"
                k = kind.strip().upper()
                if k not in GEPETTO_RETYPES:
                    hint = did_you_mean(k, list(GEPETTO_RETYPES))
                    hint_text = f" (did you mean '{hint}'?)" if hint else ""
                    problems.add(f"{where}: unknown joint type '{kind}'{hint_text}; valid: {', '.join(GEPETTO_RETYPES)}")
                    continue
                sc.retypes.append(Retype(name, k, where))


def _is_pair(p) -> bool:
    return isinstance(p, (list, tuple)) and len(p) == 2 and all(isinstance(x, str) and x for x in p)


def gepetto_loops(
    sc: Sidecar,
    links: Sequence[str],
    joint_children: Mapping[str, str],
    problems: Problems,
) -> list[LoopFields]:
    """Turn the ``closed_loop`` pairs into loops, resolving frame names.

    Args:
        links: link names of the URDF.
        joint_children: URDF joint name -> child link (the joint's frame is that link's frame).

    A name that is both a link and a joint whose child is another link is ambiguous
    and reported. Loop names: ``closed_loop_<i>`` (see module doc).
    """
    link_set = set(links)
    out = []
    for p in sc.pairs:
        ends = []
        for name in (p.frame_a, p.frame_b):
            if name in joint_children and name in link_set and joint_children[name] != name:
                problems.add(
                    f"{p.where}: '{name}' is both a link and a joint (moving link '{joint_children[name]}'); "
                    "rename one of them in the URDF"
                )
                ends.append("")
            elif name in link_set:
                ends.append(name)
            elif name in joint_children:
                ends.append(joint_children[name])
            else:
                problems.unknown("frame", name, list(link_set) + list(joint_children), p.where)
                ends.append("")
        if not all(ends):
            continue
        out.append(
            LoopFields(
                name=f"closed_loop_{p.index}",
                type=p.loop_type,
                predecessor=ends[0],
                successor=ends[1],
                predecessor_origin=identity_origin(),
                successor_origin=identity_origin(),
                axis=None,
                axis2=None,
                source=p.source,
                where=p.where,
            )
        )
    return out


# --------------------------------------------------------------------------- cdof


def _read_cdof(doc: Mapping[str, Any], sc: Sidecar, problems: Problems) -> None:
    label = sc.label
    if "loops" in doc:
        loops = doc["loops"]
        if not isinstance(loops, list):
            problems.add(f"{label}: loops: expected a list of loop mappings, got a {_kind(loops)}")
        else:
            for i, entry in enumerate(loops, start=1):
                fields = _read_loop_entry(entry, i, label, problems)
                if fields is not None:
                    sc.loops.append(fields)
    if "end_effector" in doc:
        sc.end_effectors = _names(doc["end_effector"], f"{label}: end_effector", problems)
    if "actuated" in doc:
        names = _names(doc["actuated"], f"{label}: actuated", problems)
        if names is not None:
            sc.actuated, sc.actuated_where = names, f"{label}: actuated"
    if "expect" in doc:
        sc.expect = _read_expect(doc["expect"], label, problems)


def _read_loop_entry(entry, i: int, label: str, problems: Problems) -> LoopFields | None:
    if not isinstance(entry, dict):
        problems.add(f"{label}: loops entry {i}: expected a mapping (name, type, predecessor, successor, axis...), got a {_kind(entry)}")
        return None
    name = entry.get("name")
    element = f"loops entry {i} '{name}'" if isinstance(name, str) and name else f"loops entry {i}"
    where = f"{label}: {element}"
    ok = True
    misspelled = set()  # required keys written wrong: not reported again as missing
    for key in entry:
        if key not in LOOP_KEYS:
            misspelled.add(_unknown_key(where, key, LOOP_KEYS, problems))
            ok = False
    if name is None:
        name = f"loop_{i}"
    elif not isinstance(name, str) or not name:
        problems.add(f"{where}: name: expected a non-empty string, got {name!r}")
        ok = False
    ltype = entry.get("type")
    if ltype is None:
        if "type" not in misspelled:
            problems.add(f"{where}: missing 'type'; valid types: {', '.join(LOOP_CONSTRAINT_COUNT)}")
        ok = False
    elif not isinstance(ltype, str):
        problems.add(f"{where}: type: expected a string, got {ltype!r}")
        ok = False
    if "successor" in entry and "sucessor" in entry:
        problems.add(f"{where}: both 'successor' and 'sucessor'; keep one")
        ok = False
    ends = {}
    for role, keys in (("predecessor", ("predecessor",)), ("successor", ("successor", "sucessor"))):
        key = next((k for k in keys if k in entry), None)
        if key is None:
            if not misspelled.intersection(keys):
                problems.add(f"{where}: missing '{role}' (a link name, or {{name: LINK, origin: {{xyz: [...], rpy: [...]}}}})")
            ok = False
            continue
        end = _read_end(entry[key], f"{where}: {key}", problems)
        if end is None:
            ok = False
        else:
            ends[role] = end
    axes = {}
    for key in ("axis", "axis2"):
        if key in entry:
            try:
                axes[key] = vector_from_yaml(entry[key])
            except BadValue as exc:
                problems.add(f"{where}: {key}: {exc}")
                ok = False
    if not ok:
        return None
    return LoopFields(
        name=name,
        type=str(ltype),
        predecessor=ends["predecessor"][0],
        successor=ends["successor"][0],
        predecessor_origin=ends["predecessor"][1],
        successor_origin=ends["successor"][1],
        axis=axes.get("axis"),
        axis2=axes.get("axis2"),
        source=f"{label} {element}",
        where=where,
    )


def _read_end(value, where: str, problems: Problems) -> tuple[str, np.ndarray] | None:
    """(link name, (4, 4) origin) of a predecessor/successor entry."""
    if isinstance(value, str) and value:
        return value, identity_origin()
    if not isinstance(value, dict):
        problems.add(f"{where}: expected a link name or a mapping {{name, origin}}, got {value!r}")
        return None
    ok = True
    for key in value:
        if key not in END_KEYS:
            _unknown_key(where, key, END_KEYS, problems)
            ok = False
    link = value.get("name")
    if not isinstance(link, str) or not link:
        problems.add(f"{where}: name: expected the link's name, got {link!r}")
        ok = False
    origin = value.get("origin")
    xyz, rpy = np.zeros(3), np.zeros(3)
    if origin is not None:
        if not isinstance(origin, dict):
            problems.add(f"{where}: origin: expected a mapping {{xyz: [x, y, z], rpy: [r, p, y]}}, got {origin!r}")
            return None
        for key in origin:
            if key not in ORIGIN_KEYS:
                _unknown_key(f"{where}: origin", key, ORIGIN_KEYS, problems)
                ok = False
        try:
            if "xyz" in origin:
                xyz = vector_from_yaml(origin["xyz"])
        except BadValue as exc:
            problems.add(f"{where}: origin: xyz: {exc}")
            ok = False
        try:
            if "rpy" in origin:
                rpy = vector_from_yaml(origin["rpy"])
        except BadValue as exc:
            problems.add(f"{where}: origin: rpy: {exc}")
            ok = False
    if not ok:
        return None
    return str(link), make_transform(xyz, rpy)


def _read_expect(value, label: str, problems: Problems) -> dict[str, str]:
    where = f"{label}: expect"
    if not isinstance(value, dict):
        problems.add(f"{where}: expected a mapping key: value (e.g. mobility: 1), got {value!r}")
        return {}
    out = {}
    for key, v in value.items():
        if not isinstance(key, str):
            problems.add(f"{where}: keys must be strings such as 'mobility', got {key!r}")
            continue
        if isinstance(v, bool):
            out[key] = "true" if v else "false"
        elif isinstance(v, (int, float, str)):
            out[key] = str(v)
        elif isinstance(v, list) and all(isinstance(x, (int, float, str)) and not isinstance(x, bool) for x in v):
            out[key] = "[" + ",".join(str(x) for x in v) + "]"  # the command line's list syntax
        else:
            problems.add(f"{where}: {key}: expected a value (number, true/false, text or a list of them), got {v!r}")
    return out


# --------------------------------------------------------------------------- helpers


def _names(value, where: str, problems: Problems, dedupe: bool = True) -> tuple[str, ...] | None:
    """A tuple of names from a string or a list of strings (order kept; duplicates dropped if ``dedupe``)."""
    if isinstance(value, str) and value:
        return (value,)
    if isinstance(value, list) and all(isinstance(v, str) and v for v in value):
        return tuple(dict.fromkeys(value)) if dedupe else tuple(value)
    problems.add(f"{where}: expected a name or a list of names, got {value!r}")
    return None


def _unknown_key(where: str, key, known: Sequence[str], problems: Problems) -> str | None:
    """Record an unknown key; return the known key it is probably a misspelling of (or None)."""
    hint = did_you_mean(str(key), list(known))
    hint_text = f" (did you mean '{hint}'?)" if hint else ""
    problems.add(f"{where}: unknown key '{key}'{hint_text}; known keys: {', '.join(known)}")
    return hint


def _count(n: int, one: str, many: str | None = None) -> str:
    return f"{n} {one if n == 1 else (many or one + 's')}"


def _kind(value) -> str:
    kinds = {list: "list", dict: "mapping", str: "string", int: "number", float: "number", bool: "boolean",
             type(None): "null"}
    return kinds.get(type(value), type(value).__name__)
