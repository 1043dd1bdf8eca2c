"""Scan blocks: a scan's grid cut into blocks that are pure functions of their inputs.

A grid of ``n_0 x n_1 x ... x n_k`` points is cut along its first (outer) varied joint
into blocks of whole rows, about :data:`BLOCK_TARGET_POINTS` points each. The cut
depends on the grid alone, never on the number of processes. Each block is scanned
by :func:`cdof.scanning.scan` on its own sub-grid (the same joint values, bit for bit,
as in the whole grid), from the nominal pose, continuing from its own anchors. So a
block's rows depend only on the model file, the options and the block: run in this
process, on ``N`` worker processes (:mod:`cdof.parallel`) or on a Dask cluster
(:mod:`cdof.scan_dask`), the file written is the same, byte for byte, and a block
lost with its worker is simply computed again.

The CSV of the whole scan is the first block's header (with the whole grid written
in it), then every block's rows in block order (``index`` shifted to the whole
grid), then every block's located rows (``located = 1``: singular points and mode
transitions between grid points) in block order, ``index`` numbered on after the whole
grid's last point, then every block's trailing records (the same located points as
comments) in block order, then the end marker when the engine writes one.
Operation modes are numbered as met over the whole scan: mode 0 is the nominal
pose's in every block; the others are renumbered in block order.

After each block's rows the file holds its record (``# block N: {...}``, JSON: its
located rows and trailing records, modes, counts), and the preamble says the file is
laid out in blocks (:data:`LAYOUT_RECORD`): ``--resume`` keeps the blocks whose rows
and record are whole (:func:`read_kept_blocks`) and computes the others, into the
file an uninterrupted run writes.

For one varied joint (a 1-D scan) the located points between two blocks need the
points on both sides: each block is computed two points further than the rows it
owns; the two extra rows are dropped, and so are points located in the segment
after its last owned point (the next block locates them).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np

from .errors import CdofError, InputError
from .scanning import ScanAxis, ScanCounts, ScanResult, parse_vary

#: Points per block, about: large enough that a block's start-up (load, nominal pose,
#: generic ranks, walk to its first row) costs a few per cent of its work.
BLOCK_TARGET_POINTS = 8192
#: Extra outer-axis points computed past a 1-D block's last owned point.
OVERLAP_1D = 2


@dataclass(frozen=True)
class SubAxis(ScanAxis):
    """A run of consecutive values of a whole :class:`ScanAxis` (the same floats, bit for bit).

    ``lo``, ``hi`` and ``n`` describe the run; ``values`` are taken from the whole
    axis's ``linspace``, so the block's points are the whole grid's.
    """

    whole_lo: float = 0.0
    whole_hi: float = 0.0
    whole_n: int = 1
    first: int = 0

    @property
    def values(self) -> np.ndarray:
        return np.linspace(self.whole_lo, self.whole_hi, self.whole_n)[self.first:self.first + self.n]

    @classmethod
    def of(cls, axis: ScanAxis, first: int, stop: int) -> "SubAxis":
        v = axis.values
        return cls(axis.joint, float(v[first]), float(v[stop - 1]), stop - first, float(axis.lo), float(axis.hi),
                   int(axis.n), first)


@dataclass(frozen=True)
class ScanJob:
    """The whole scan, as plain data (pickled to workers).

    Attributes:
        model: the model file (it must be readable at this path by every worker).
        model_sha256: SHA-256 of the model file and of its sidecar: a worker that
            reads other bytes refuses the block.
        axes: the varied joints.
        loops, end_effector, actuated, at, tol, use_limits, strict: as for :func:`cdof.scanning.scan`.
    """

    model: str
    model_sha256: str
    axes: tuple[ScanAxis, ...]
    loops: str | None = None
    end_effector: str | None = None
    actuated: tuple[str, ...] | None = None
    at: dict[str, float] = field(default_factory=dict)
    tol: Any = None
    use_limits: bool = True
    strict: bool = False

    @property
    def points(self) -> int:
        return math.prod(a.n for a in self.axes)


@dataclass(frozen=True)
class Block:
    """Rows ``first_row:stop_row`` of the outer axis (owned), computed to ``compute_stop``.

    Attributes:
        number: position of the block in the scan (0, 1, ...).
        first_row, stop_row: the outer-axis rows whose points this block writes.
        compute_stop: the outer-axis row the block is computed to (``stop_row``, or
            up to :data:`OVERLAP_1D` more in a 1-D scan).
        start, stop: the flat grid indices of its owned points.
    """

    number: int
    first_row: int
    stop_row: int
    compute_stop: int
    start: int
    stop: int


def plan_blocks(axes: Sequence[ScanAxis], target_points: int = BLOCK_TARGET_POINTS) -> list[Block]:
    """Cut the grid of ``axes`` into blocks of whole outer-axis rows (depends on the grid only).

    Example:
        >>> [(b.first_row, b.stop_row, b.start, b.stop) for b in plan_blocks([ScanAxis("a", 0, 1, 5),
        ...                                                                     ScanAxis("b", 0, 1, 3)], 6)]
        [(0, 2, 0, 6), (2, 4, 6, 12), (4, 5, 12, 15)]
    """
    n0 = axes[0].n
    inner = math.prod(a.n for a in axes[1:])
    rows = max(1, target_points // max(inner, 1))
    out = []
    for k, r0 in enumerate(range(0, n0, rows)):
        r1 = min(n0, r0 + rows)
        extra = min(n0, r1 + OVERLAP_1D) if len(axes) == 1 else r1
        out.append(Block(k, r0, r1, extra, r0 * inner, r1 * inner))
    return out


def model_sha256(model: str | os.PathLike, loops: str | os.PathLike | None = None) -> str:
    """SHA-256 of the model file's bytes and of its sidecar's (given or found beside it)."""
    from .loading.sidecar import find_sidecar

    files = [os.fspath(model)]
    side = os.fspath(loops) if loops is not None else find_sidecar(os.fspath(model))
    if side:
        files.append(side)
    from .scan_files import file_sha256

    return file_sha256(files)


# ------------------------------------------------------------------ one block
@dataclass
class BlockOutput:
    """What one block gives (sent back from its worker).

    Attributes:
        block: the block.
        preamble: the comment records before the column names (the whole grid written in).
        header: the column-names record.
        rows: the data records, ``index`` shifted to the whole grid, modes still the block's.
        trailer: the comment records after the rows (located points, mode transitions).
        located_rows: the block's located rows (``located = 1``), ``index`` still the block's:
            its singular points, then its mode transitions.
        located_points: how many of ``located_rows`` are singular points (the others are transitions).
        complete_marker: the record the engine ends a finished file with, or None.
        result: the block's :class:`ScanResult`, cut to its owned points.
        modes: the block's operation modes (``ScanResult.modes``), or None.
        seconds: time the block took in its worker [s].
        summary: the block's owned points counted (``counts``: :meth:`ScanCounts.as_dict`),
            the kinds of its located singular points (``singular_kinds``) and its number of
            located transitions (``transitions``).
        warnings: the scan's warnings (values outside the joint limits).
    """

    block: Block
    preamble: list[str]
    header: str
    rows: list[str]
    trailer: list[str]
    complete_marker: str | None
    result: ScanResult | None
    modes: list[dict] | None
    seconds: float
    located_rows: list[str] = field(default_factory=list)
    located_points: int = 0
    summary: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def _axis_text(a: ScanAxis) -> str:
    return f"{a.joint} = {a.lo}:{a.hi}:{a.n}"


def _whole_grid_record(record: str, sub: ScanAxis, whole: ScanAxis) -> str:
    """``record`` of a block's header with its sub-grid description replaced by the whole grid's."""
    record = record.replace(_axis_text(sub), _axis_text(whole))
    m = re.match(r"(# \w+: )(\{.*\})$", record)
    if m:
        try:
            obj = json.loads(m.group(2))
        except ValueError:
            return record
        for dump in (lambda o: json.dumps(o, sort_keys=True, separators=(", ", ": ")), json.dumps):
            if dump(obj) == m.group(2):
                sub_l, whole_l = [sub.joint, sub.lo, sub.hi, sub.n], [whole.joint, whole.lo, whole.hi, whole.n]
                return m.group(1) + dump(_replace_list(obj, sub_l, whole_l))
    return record


def _replace_list(obj, old: list, new: list):
    if isinstance(obj, list):
        if obj == old:
            return list(new)
        return [_replace_list(v, old, new) for v in obj]
    if isinstance(obj, dict):
        return {k: _replace_list(v, old, new) for k, v in obj.items()}
    return obj


def _split_file(text: str) -> tuple[list[str], str, list[str], list[str], str | None]:
    """A scan file's records: (preamble, header, rows, trailer, end marker)."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    preamble: list[str] = []
    header = None
    rows: list[str] = []
    trailer: list[str] = []
    marker = None
    for line in lines:
        if header is None:
            if line.startswith("#") or not line:
                preamble.append(line)
            else:
                header = line
        elif line.startswith("#"):
            trailer.append(line)
        elif line:
            rows.append(line)
    if trailer and trailer[-1].strip() == "# complete":
        marker = trailer.pop()
    return preamble, header or "", rows, trailer, marker


def _located_value(record: str, joint: str) -> float | None:
    m = re.search(r"(?:: |, )" + re.escape(joint) + r" = ([-+0-9.eEinfa]+)", record)
    try:
        return float(m.group(1)) if m else None
    except ValueError:
        return None


def _beyond(value: float | None, bound: float, step_sign: float) -> bool:
    return value is not None and (value - bound) * step_sign > 0


def _located_kept(res: ScanResult, joint: str, bound: float, sign: float) -> np.ndarray:
    """Per located row of ``res`` (its singular points, then its transitions): False when it was
    located in the segment past ``bound`` (a 1-D block's overlap: the next block locates it)."""
    return np.array([not (p.get("where") == "workspace boundary" and _beyond(p["values"].get(joint), bound, sign))
                     for p in res.singular_points]
                    + [not _beyond(t.get("values", {}).get(joint), bound, sign) for t in res.transitions], dtype=bool)


def _take(res: ScanResult, keep: np.ndarray) -> ScanResult:
    """``res`` (a located result) with only the entries ``keep`` (bool, one per entry)."""
    changes = {f.name: getattr(res, f.name)[keep] for f in dataclasses.fields(res)
               if isinstance(getattr(res, f.name), np.ndarray) and getattr(res, f.name).ndim >= 1
               and len(getattr(res, f.name)) == len(keep)}
    return dataclasses.replace(res, **changes)


def _cut_result(res: ScanResult, owned: int, computed: int, joint: str, bound: float, sign: float) -> ScanResult:
    """``res`` cut to its first ``owned`` points; segment-located entries past ``bound`` dropped."""
    changes: dict[str, Any] = {}
    if res.located is not None:
        changes["located"] = _take(res.located, _located_kept(res, joint, bound, sign))
    for f in dataclasses.fields(res):
        v = getattr(res, f.name)
        if isinstance(v, np.ndarray) and v.ndim >= 1 and len(v) == computed and owned != computed:
            changes[f.name] = v[:owned]
    if hasattr(res, "singular_points"):
        changes["singular_points"] = [p for p in res.singular_points
                                      if not (p.get("where") == "workspace boundary"
                                              and _beyond(p["values"].get(joint), bound, sign))]
    if hasattr(res, "transitions"):
        changes["transitions"] = [t for t in res.transitions  # type: ignore[attr-defined]
                                  if not _beyond(t.get("values", {}).get(joint), bound, sign)]
    return dataclasses.replace(res, **changes)


#: The model the blocks of this process read: (file, its SHA-256, sidecar, actuators) -> loaded.
_LOADED: dict = {}


def _loaded_model(job: ScanJob):
    """The job's model, loaded once per process and model bytes (the blocks of one scan
    share it; loading is a pure function of the files, and nothing the scan computes is
    kept on it but the engines, which depend on the model alone)."""
    from .api import load

    key = (job.model, job.model_sha256, job.loops, job.actuated)
    if key not in _LOADED:
        _LOADED.clear()  # one model at a time
        _LOADED[key] = load(job.model, job.loops, job.actuated, None)
    return _LOADED[key]


def warm_worker(files: tuple[str, str | None, tuple[str, ...] | None]) -> None:
    """A worker's start ahead of its blocks (:func:`cdof.parallel.prestart`): the scan's
    modules imported and the model ``(file, sidecar, actuators)`` read into the cache of
    :func:`_loaded_model` (a file that does not load is left to the blocks to report)."""
    from . import finite_mobility, scanning  # noqa: F401  (imported for their start-up cost)

    model, loops, actuated = files
    try:
        _loaded_model(ScanJob(model, model_sha256(model, loops), (), loops, None, actuated))
    except Exception:  # noqa: BLE001  the parent reports the model's faults
        _LOADED.clear()


#: The whole grid's closed spine, per job, in this process (:func:`_grid_spine`).
_SPINES: dict = {}
#: Grids with more lines than this close each block's spine on its own instead (closing the
#: whole grid's at once would raise the peak memory: one pose a line, and its kinematics
#: while it is closed; a 216^3 grid has 46,656 lines: 279 MB peak against 259 MB).
SPINE_MAX_LINES = 20_000


def _grid_spine(job: ScanJob, loaded):
    """The closed spine of the job's whole grid (two or more axes), closed once per process
    and job (:func:`cdof.scanning.close_spine`: a pure function of the job, so every process
    and cluster worker continues a block's lines from the same points)."""
    from .scanning import close_spine

    key = (job.model, job.model_sha256, job.axes, job.loops, job.end_effector, job.actuated,
           tuple(sorted(job.at.items())), job.tol, job.use_limits)
    if key not in _SPINES:
        _SPINES.clear()  # one scan at a time
        _SPINES[key] = close_spine(loaded, job.axes, job.end_effector, dict(job.at), job.tol, job.use_limits)
    return _SPINES[key]


def run_block(job: ScanJob, block: Block, keep_result: bool = True) -> BlockOutput:
    """Scan one block (a pure function of ``job`` and ``block``).

    The model is read after checking that its bytes are the ones the scan was planned
    for (loaded once per process and model: :func:`_loaded_model`).

    Raises:
        InputError: the model file here is not the one of the scan.
    """
    from .scan_files import MemoryOutput
    from .scanning import scan

    started = time.perf_counter()
    here = model_sha256(job.model, job.loops)
    if here != job.model_sha256:
        raise InputError(f"{job.model}: this worker reads another model file (or sidecar) than the one the scan "
                         "was started with: give every worker the same files (a shared folder)")
    loaded = _loaded_model(job)
    whole0 = job.axes[0]
    sub0 = SubAxis.of(whole0, block.first_row, block.compute_stop)
    axes = [sub0] + list(job.axes[1:])
    inner = math.prod(a.n for a in job.axes[1:])
    owned, computed = block.stop - block.start, (block.compute_stop - block.first_row) * inner
    memory = MemoryOutput()
    spine = None
    lines_per_row = math.prod(a.n for a in job.axes[1:-1])
    if len(job.axes) > 1 and whole0.n * lines_per_row <= SPINE_MAX_LINES:
        # the lines continue from the whole grid's spine, closed once per process
        spine = _grid_spine(job, loaded).for_rows(block.first_row, block.compute_stop - block.first_row,
                                                  lines_per_row, job.axes[-1].n)
    res = scan(loaded, axes, loops=job.loops, end_effector=job.end_effector, at=dict(job.at), tol=job.tol,
               out=memory, progress=False, use_limits=job.use_limits, strict=job.strict,
               keep=True if keep_result or computed != owned else None, spine=spine)
    text = memory.text
    preamble, header, rows, trailer, marker = _split_file(text)
    preamble = [_whole_grid_record(r, sub0, whole0) for r in preamble]
    located_rows = [r for r in rows if r.split(",", 2)[1] == "1"]
    kept = np.ones(len(located_rows), dtype=bool)
    n_found = len(res.singular_points)  # the first n_found located rows are singular points
    rows = [r for r in rows if r.split(",", 2)[1] != "1"][:owned]
    shifted = []
    for r in rows:
        head, sep, rest = r.partition(",")
        shifted.append(f"{int(head) + block.start}{sep}{rest}")
    values = whole0.values
    sign = 1.0 if whole0.hi >= whole0.lo else -1.0
    if computed != owned:  # 1-D: drop what was located after the last owned point
        bound = float(values[block.stop_row]) if block.stop_row < whole0.n else math.inf
        kept = _located_kept(res, whole0.joint, bound, sign)
        located_rows = [r for r, k in zip(located_rows, kept) if k]
        trailer = [t for t in trailer
                   if not ((t.startswith("# singular point (workspace boundary)") or t.startswith("# mode transition"))
                           and _beyond(_located_value(t, whole0.joint), bound, sign))]
        res = _cut_result(res, owned, computed, whole0.joint, bound, sign)
    modes = list(getattr(res, "modes", None) or []) or None
    n_points = int(kept[:n_found].sum())
    counts = ScanCounts.of_result(res) if len(res.closed) == owned or res.counts is None else res.counts
    summary = {"counts": counts.as_dict(), "singular_kinds": [list(p["kinds"]) for p in res.singular_points],
               "transitions": len(res.transitions)}
    return BlockOutput(block, preamble, header, shifted, trailer, marker, res if keep_result else None, modes,
                       time.perf_counter() - started, located_rows, n_points, summary, list(res.warnings))


def run_block_task(task: tuple[ScanJob, Block, bool]) -> BlockOutput:
    """:func:`run_block` on one ``(job, block, keep_result)`` tuple (for process pools)."""
    return run_block(*task)


# ------------------------------------------------------------------ the whole
class _ModeNumbers:
    """Operation modes numbered over the whole scan, in block order."""

    def __init__(self):
        self.keys: list[tuple] = []

    @staticmethod
    def _key(mode: dict) -> tuple:
        return tuple(sorted((k, json.dumps(v, sort_keys=True)) for k, v in mode.items() if k != "index"))

    def mapping(self, modes: list[dict] | None) -> dict[int, int]:
        out = {}
        for m in modes or []:
            key = self._key(m)
            if key not in self.keys:
                self.keys.append(key)
            out[int(m["index"])] = self.keys.index(key)
        return out

    def modes(self, seen: list[dict]) -> list[dict]:
        by_key = {self._key(m): m for m in seen}
        return [{**by_key[k], "index": i} for i, k in enumerate(self.keys) if k in by_key]


def _renumber_rows(rows: list[str], column: int | None, mapping: dict[int, int]) -> list[str]:
    if column is None or all(k == v for k, v in mapping.items()):
        return rows
    out = []
    for r in rows:
        cells = r.split(",")
        if len(cells) > column and cells[column].lstrip("-").isdigit():
            m = int(cells[column])
            cells[column] = str(mapping.get(m, m))
            r = ",".join(cells)
        out.append(r)
    return out


def _renumber_trailer(trailer: list[str], mapping: dict[int, int]) -> list[str]:
    def sub(m: re.Match) -> str:
        a, b = int(m.group(1)), int(m.group(2))
        return f"mode {mapping.get(a, a)} -> {mapping.get(b, b)}"

    return [re.sub(r"mode (-?\d+) -> (-?\d+)", sub, t) if t.startswith("# mode transition") else t for t in trailer]


def _renumber_result(res: ScanResult, mapping: dict[int, int]) -> ScanResult:
    changes: dict[str, Any] = {}
    om = getattr(res, "operation_mode", None)
    if isinstance(om, np.ndarray) and mapping:
        changes["operation_mode"] = np.array([mapping.get(int(m), int(m)) for m in om], dtype=om.dtype)
    tr = getattr(res, "transitions", None)
    if tr:
        changes["transitions"] = [{**t, **{k: mapping.get(int(t[k]), int(t[k])) for k in ("from_mode", "to_mode")
                                          if k in t}} for t in tr]
    loc = getattr(res, "located", None)
    if loc is not None and mapping:
        changes["located"] = _renumber_result(loc, mapping)
    return dataclasses.replace(res, **changes) if changes else res


def merge_results(parts: list[ScanResult], axes: Sequence[ScanAxis], modes: list[dict] | None) -> ScanResult:
    """One :class:`ScanResult` of the whole grid from its blocks' (already renumbered)."""
    first = parts[0]
    changes: dict[str, Any] = {"axes": list(axes)}
    for f in dataclasses.fields(first):
        v = getattr(first, f.name)
        if isinstance(v, np.ndarray) and v.ndim >= 1:
            changes[f.name] = np.concatenate([getattr(p, f.name) for p in parts], axis=0)
        elif f.name in ("singular_points", "transitions"):
            changes[f.name] = [x for p in parts for x in getattr(p, f.name)]
        elif f.name == "warnings":
            changes[f.name] = list(dict.fromkeys(w for p in parts for w in getattr(p, f.name)))
        elif f.name == "located" and all(p.located is not None for p in parts):
            # as in one scan: every block's singular points, then every block's transitions
            locs = [p.located for p in parts if p.located is not None]
            sps = [_take(lc, np.arange(len(lc.values)) < len(p.singular_points)) for lc, p in zip(locs, parts)]
            trs = [_take(lc, np.arange(len(lc.values)) >= len(p.singular_points)) for lc, p in zip(locs, parts)]
            changes[f.name] = merge_results(sps + trs, axes, modes)
    if modes is not None and hasattr(first, "modes"):
        changes["modes"] = modes
    return dataclasses.replace(first, **changes)


@dataclass
class BlockScanSummary:
    """What a block scan wrote, and its merged :class:`ScanResult` when kept.

    Attributes:
        points, blocks: grid points and blocks written (kept ones included).
        result: the merged result (None unless ``keep``, or when blocks were kept from the file).
        seconds: wall time of the writing loop [s].
        counts: the whole grid's counts (modes renumbered over the scan).
        singular_kinds: the kinds of every located singular point, in file order.
        transitions: located mode transitions.
        modes: the scan's operation modes, numbered over the whole scan.
        warnings: the blocks' warnings (each once).
        kept_blocks: blocks kept from the file (``--resume``).
    """

    points: int
    blocks: int
    result: ScanResult | None
    seconds: float
    counts: ScanCounts | None = None
    singular_kinds: list = field(default_factory=list)
    transitions: int = 0
    modes: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    kept_blocks: int = 0


#: The record written after each block's rows: ``# block N: {...}`` (JSON on one line: the
#: block's located rows and trailing records, modes and counts), so a resumed scan can keep
#: the block whole.
BLOCK_RECORD = "# block "
#: The preamble record of a file written in blocks (before the column names).
LAYOUT_RECORD = "# layout: blocks (each block's rows are followed by its '# block N' record)"


@dataclass
class KeptBlocks:
    """The complete blocks of an interrupted block-scan file (``--resume``).

    Attributes:
        text: the file's records up to the last kept block's record (preamble, column
            names, rows and block records), each ended by a line break.
        records: the kept blocks' records (parsed JSON), in block order.
        points: the grid points they hold.
    """

    text: str
    records: list[dict]
    points: int


def is_block_file(path: str | os.PathLike) -> bool | None:
    """Whether the scan file ``path`` was written in blocks (its preamble holds
    :data:`LAYOUT_RECORD`): True; False for a file with rows written by
    :func:`cdof.scanning.scan`; None when it holds no row (or cannot be read)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            header_seen = False
            for line in f:
                if not header_seen:
                    if line.rstrip("\n") == LAYOUT_RECORD:
                        return True
                    header_seen = not line.startswith("#") and bool(line.strip())
                    continue
                return False if not line.startswith("#") and line.strip() else None
            return None
    except OSError:
        return None


def read_kept_blocks(path: str | os.PathLike, blocks: Sequence[Block]) -> KeptBlocks | None:
    """The blocks of ``path`` (a block-scan file of this grid, its identity already checked)
    that are whole: their rows, in order, followed by their record. None when there is none.

    Raises:
        InputError: a row is not the point expected there (an edited file).
    """
    with open(path, encoding="utf-8") as f:
        text = f.read()
    lines = text.split("\n")
    lines.pop()  # "" after the last line break, or a record cut by a kill
    out: list[str] = []
    header_seen = False
    records: list[dict] = []
    pending: list[str] = []
    keep_upto = 0  # lines of ``out`` that belong to kept blocks (and the preamble)
    points = 0
    for line in lines:
        if not header_seen:
            out.append(line)
            if not line.startswith("#") and line:
                header_seen = True
                keep_upto = len(out)
            continue
        k = len(records)
        if line.startswith(BLOCK_RECORD):
            if k >= len(blocks) or not line.startswith(f"{BLOCK_RECORD}{k}: "):
                break
            b = blocks[k]
            if len(pending) != b.stop - b.start:
                break
            try:
                rec = json.loads(line.split(": ", 1)[1])
            except ValueError:
                break
            for j, row in enumerate(pending):
                if row.split(",", 1)[0] != str(b.start + j):
                    raise InputError(f"--resume: {path}: row {b.start + j + 1} is not point {b.start + j} of this "
                                     "scan (the file was edited or is corrupt): drop --resume and add --force")
            out += pending + [line]
            keep_upto = len(out)
            records.append(rec)
            points += b.stop - b.start
            pending = []
        elif line.startswith("#") or not line:
            break  # the located rows' records or the end marker: the grid is over
        else:
            if k < len(blocks) and int(line.split(",", 1)[0]) >= blocks[-1].stop:
                break  # a located row
            pending.append(line)
    if not records:
        return None
    return KeptBlocks("".join(r + "\n" for r in out[:keep_upto]), records, points)


Runner = Callable[[ScanJob, list[Block], bool], Iterator[BlockOutput]]


#: Fewest blocks a local scan spreads over worker processes: a worker starts in about
#: the time of one block, so with fewer this process alone is as fast.
MIN_PARALLEL_BLOCKS = 3


def local_jobs(jobs: int, n_blocks: int) -> int:
    """The processes a local scan of ``n_blocks`` blocks uses given ``--jobs``: ``jobs``,
    but one when the blocks are fewer than :data:`MIN_PARALLEL_BLOCKS` (the file is the
    same for every number)."""
    return jobs if n_blocks >= MIN_PARALLEL_BLOCKS else 1


def local_runner(jobs: int) -> Runner:
    """Run the blocks on ``jobs`` local processes (this process for ``jobs == 1``, or for a
    scan of fewer than :data:`MIN_PARALLEL_BLOCKS` blocks), in order."""
    from .parallel import ordered_map

    def run(job: ScanJob, blocks: list[Block], keep: bool) -> Iterator[BlockOutput]:
        yield from ordered_map(run_block_task, [(job, b, keep) for b in blocks], local_jobs(jobs, len(blocks)))

    return run


def make_job(model: str | os.PathLike, vary: Sequence[ScanAxis | str], *, loops=None, end_effector=None,
             actuated: Sequence[str] | None = None, at: dict[str, float] | None = None, tol=None,
             use_limits: bool = True, strict: bool = False) -> ScanJob:
    """The :class:`ScanJob` of a scan (checks the arguments and hashes the model file)."""
    axes = tuple(parse_vary(v) if isinstance(v, str) else v for v in vary)
    if not axes:
        raise InputError("scan: give at least one --vary J=LO:HI:N")
    if not isinstance(model, (str, os.PathLike)):
        raise InputError("a block scan needs the model as a file path (each worker loads it)")
    path = os.fspath(model)
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    return ScanJob(path, model_sha256(path, loops), axes, None if loops is None else os.fspath(loops), end_effector,
                   None if actuated is None else tuple(actuated), dict(at or {}), tol, bool(use_limits), bool(strict))


def check_output(out: str | os.PathLike, job: ScanJob) -> None:
    """Refuse an ``out`` that would overwrite the model, its sidecar or a file that is not a cdof scan.

    Raises:
        InputError: naming the file and what to do.
    """
    p = os.fspath(out)
    for mine in (job.model, job.loops):
        if mine and os.path.exists(p) and os.path.samefile(p, mine):
            raise InputError(f"--out {p} is the model or its sidecar: give another --out")
    if os.path.isfile(p) and os.path.getsize(p) > 0:
        with open(p, "rb") as f:
            if f.read(len(b"# cdof scan")) != b"# cdof scan":
                raise InputError(f"--out {p} exists and is not a cdof scan: add --force to overwrite it, "
                                 "or give another --out")


class _Appender:
    """The scan file being written (:func:`cdof.scan_files.open_for_writing`): a write error
    (a full disk, ``ulimit -f``) is one :class:`cdof.errors.OutputError` naming the file and ``--resume``."""

    def __init__(self, path, mode: str):
        from .scan_files import open_for_writing

        self.path = os.fspath(path)
        self.fh = open_for_writing(self.path, mode)

    def write(self, text: str) -> None:
        from .scan_files import write_and_flush

        write_and_flush(self.fh, self.path, text)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        try:
            self.fh.close()
        except OSError:
            pass


def write_blocks(job: ScanJob, outputs: Iterable[BlockOutput], out: str | os.PathLike | None, *, keep: bool = True,
                 on_block: Callable[[BlockOutput, int, int], None] | None = None,
                 on_result: Callable[[ScanResult], None] | None = None,
                 kept: KeptBlocks | None = None) -> BlockScanSummary:
    """Write the blocks' outputs, which arrive in block order, as one scan file (see the module doc).

    After each block's rows comes its record (:data:`BLOCK_RECORD`). With ``kept``
    (``--resume``), the file is first rewritten atomically with the kept blocks, and
    ``outputs`` are the blocks after them. ``on_result`` sees each block's (renumbered)
    :class:`ScanResult` before it is dropped (``keep=False``) or kept for the merged result.
    The file is opened at the first block (a block that fails first leaves it as it was).
    """
    from .atomic_files import atomic_write_text

    started = time.perf_counter()
    numbers = _ModeNumbers()
    fh = None
    trailer: list[str] = []
    located: list[str] = []
    located_tr: list[str] = []
    marker = None
    parts: list[ScanResult] = []
    seen_modes: list[dict] = []
    done = n_blocks = 0
    column = None
    counts = ScanCounts()
    singular_kinds: list = []
    n_transitions = 0
    warnings: list[str] = []
    for rec in (kept.records if kept else []):
        numbers.mapping(rec["modes"])
        seen_modes += rec["modes"] or []
        located += rec["located_rows"][:rec["located_points"]]
        located_tr += rec["located_rows"][rec["located_points"]:]
        trailer += rec["trailer"]
        marker = marker or rec["marker"]
        counts.merge(ScanCounts.from_dict(rec["summary"]["counts"]))
        singular_kinds += rec["summary"]["singular_kinds"]
        n_transitions += rec["summary"]["transitions"]
        warnings += [w for w in rec.get("warnings", []) if w not in warnings]
        n_blocks += 1
    done = kept.points if kept else 0
    try:
        if out and kept:
            atomic_write_text(os.fspath(out), kept.text, "--out")
            fh = _Appender(out, "a")
        for k, bo in enumerate(outputs):
            if k == 0:
                cols = bo.header.split(",")
                column = cols.index("operation_mode") if "operation_mode" in cols else None
                if out and fh is None:
                    fh = _Appender(out, "w")
                    fh.write("".join(r + "\n" for r in bo.preamble) + LAYOUT_RECORD + "\n" + bo.header + "\n")
            mapping = numbers.mapping(bo.modes)
            seen_modes += bo.modes or []
            loc = _renumber_rows(bo.located_rows, column, mapping)
            tr = _renumber_trailer(bo.trailer, mapping)
            block_counts = ScanCounts.from_dict(bo.summary["counts"])
            mapped = ScanCounts()
            mapped.merge(block_counts, mapping)
            if fh:
                record = {"located_rows": loc, "located_points": bo.located_points, "trailer": tr,
                          "modes": bo.modes, "marker": bo.complete_marker, "warnings": bo.warnings,
                          "summary": {**bo.summary, "counts": mapped.as_dict()}}
                fh.write("".join(r + "\n" for r in _renumber_rows(bo.rows, column, mapping))
                         + f"{BLOCK_RECORD}{bo.block.number}: " + json.dumps(record, sort_keys=True) + "\n")
                fh.flush()
            trailer += tr
            located += loc[:bo.located_points]
            located_tr += loc[bo.located_points:]
            marker = marker or bo.complete_marker
            counts.merge(mapped)
            singular_kinds += bo.summary.get("singular_kinds", [])
            n_transitions += bo.summary.get("transitions", 0)
            warnings += [w for w in bo.warnings if w not in warnings]
            if bo.result is not None and (keep or on_result):
                part = _renumber_result(bo.result, mapping)
                if on_result:
                    on_result(part)
                if keep:
                    parts.append(part)
            bo.result = None
            done += bo.block.stop - bo.block.start
            n_blocks += 1
            if on_block:
                on_block(bo, done, job.points)
        if fh:  # the located rows, numbered on after the whole grid: singular points, then transitions
            fh.write("".join(f"{job.points + j},{r.partition(',')[2]}\n" for j, r in enumerate(located + located_tr)))
            fh.write("".join(t + "\n" for t in trailer) + (marker + "\n" if marker else ""))
    finally:
        if fh:
            fh.close()
    modes = numbers.modes(seen_modes) if seen_modes else None
    merged = merge_results(parts, job.axes, modes) if keep and parts and not kept else None
    return BlockScanSummary(done, n_blocks, merged, time.perf_counter() - started, counts, singular_kinds,
                            n_transitions, modes or [], warnings, len(kept.records) if kept else 0)


def _progress_printer(stream, total_blocks: int, where: str) -> Callable[[BlockOutput, int, int], None]:
    started = time.perf_counter()
    count = [0]

    def show(bo: BlockOutput, done: int, total: int) -> None:
        count[0] += 1
        rate = done / max(time.perf_counter() - started, 1e-9)
        stream.write(f"\rscan: {count[0]}/{total_blocks} blocks, {done}/{total} points "
                     f"({100 * done / max(total, 1):.0f}%), {rate:,.0f}/s {where}")
        stream.flush()

    return show


def _guarded(func):
    from .arguments import guarded

    return guarded(func)


@_guarded
def scan_in_blocks(model: str | os.PathLike, vary: Sequence[ScanAxis | str], *, jobs: int | None = None,
                scheduler: str | None = None, loops=None, end_effector: str | None = None,
                actuated: Sequence[str] | None = None, at: dict[str, float] | None = None, tol=None,
                out: str | os.PathLike | None = None, keep: bool = True, progress: bool | None = None,
                target_points: int = BLOCK_TARGET_POINTS,
                on_result: Callable[[ScanResult], None] | None = None, force: bool = False,
                use_limits: bool = True, strict: bool = False,
                kept: KeptBlocks | None = None) -> BlockScanSummary:
    """:func:`cdof.scanning.scan` cut into blocks, run on ``jobs`` processes or a Dask cluster.

    Args:
        model: the model file.
        vary: the varied joints (``"J=LO:HI:N"`` or :class:`ScanAxis`); the first is cut.
        jobs: local worker processes (default: every core); ignored with ``scheduler``.
        scheduler: a Dask scheduler address (``tcp://host:8786``), or ``"local"`` for a
            ``LocalCluster`` on this machine (:mod:`cdof.scan_dask`).
        loops, end_effector, actuated, at, tol: as for :func:`cdof.scanning.scan`.
        out: the CSV file, written block by block in order as blocks finish.
        keep: keep every point's arrays (the merged :class:`ScanResult`); False keeps
            only the file, so memory stays at a few blocks' worth.
        progress: a progress line on stderr (default: when stderr is a terminal).
        on_result: called with each block's :class:`ScanResult`, in block order.
        force: overwrite an ``out`` that is not a cdof scan.
        target_points: points per block, about (part of the scan's definition: the
            same value gives the same file).
        use_limits, strict: as for :func:`cdof.scanning.scan`.
        kept: the complete blocks of the file to resume (:func:`read_kept_blocks`); the
            others are computed.

    Returns:
        A :class:`BlockScanSummary` (its ``result`` is None unless ``keep``).
    """
    from . import arguments as _args
    from .batch_check import _scheduler_argument
    from .errors import ArgumentError
    from .parallel import resolve_jobs

    model = _args.path_argument(model, "model")
    if isinstance(vary, (str, ScanAxis)):
        vary = [vary]
    if vary is None or not hasattr(vary, "__iter__") or not all(isinstance(v, (str, ScanAxis)) for v in vary):
        raise ArgumentError(f"vary must be a list of 'J=LO:HI:N' texts or cdof.ScanAxis, got {vary!r:.60}")
    scheduler = _scheduler_argument(scheduler)
    if scheduler is None:
        resolve_jobs(jobs)
    loops = _args.optional_path(loops, "loops")
    out = _args.optional_path(out, "out")
    if end_effector is not None and (not isinstance(end_effector, str) or not end_effector):
        raise ArgumentError(f"end_effector must be a link name, got {end_effector!r:.60}")
    actuated = _args.name_list(actuated, "actuated")
    at = _args.joint_values(at)
    tol = _args.tolerances(tol)
    if isinstance(target_points, bool) or not isinstance(target_points, int) or target_points < 1:
        raise ArgumentError(f"target_points must be a positive whole number, got {target_points!r:.60}")
    job = make_job(model, vary, loops=loops, end_effector=end_effector, actuated=actuated, at=at, tol=tol,
                   use_limits=use_limits, strict=strict)
    blocks = plan_blocks(job.axes, target_points)
    todo = blocks[len(kept.records):] if kept else blocks
    show = sys.stderr.isatty() if progress is None else progress
    if scheduler is not None:
        from .scan_dask import dask_runner

        runner, where = dask_runner(scheduler)
    else:
        n = resolve_jobs(jobs)
        used = local_jobs(n, len(todo))
        runner, where = local_runner(n), f"on {used} process{'es' if used > 1 else ''}"
    on_block = _progress_printer(sys.stderr, len(blocks), where) if show else None
    try:
        if out and not force and not kept:
            check_output(out, job)
        return write_blocks(job, runner(job, todo, keep or on_result is not None), out, keep=keep,
                            on_block=on_block, on_result=on_result, kept=kept)
    finally:
        if show:
            sys.stderr.write("\n")


def _identity(args, loaded, axes, opts, use_limits: bool):
    """The :class:`cdof.scan_files.ScanIdentity` of this scan (what its file's header records)."""
    from .scan_files import ScanIdentity, model_fingerprint
    from .scanning import scan_header, scan_options
    from .tolerances import Tolerances

    ees = list(opts.end_effectors or loaded.spec.end_effectors)
    header = scan_header(axes, loaded.mechanism.movable_joints)
    options = scan_options(loaded, axes, opts.at, ees[0] if ees else "", header, use_limits,
                           opts.tol or Tolerances())
    return ScanIdentity(model_fingerprint(loaded.spec, args.loops), options)


def run_command(args, warnings_hook=None) -> int:
    """``cdof scan``: the scan in blocks, on ``--jobs N`` processes (default: every core) or a
    Dask cluster (``--scheduler``); prints the summary. The file is the same for every N.

    The options are checked before any work, as ``cdof scan`` does
    (:mod:`cdof.scan_command`): grid size, ``--plot``, ``--out`` writable and not an
    input file, an existing ``--out`` that is another scan or not a scan refused without
    ``--force``; ``--out`` is locked while the scan runs. ``--resume`` keeps the complete
    blocks of the file (its header must record this model and these options).
    """
    from .cli import model_options
    from .parallel import discard_prestarted

    opts = model_options(args)
    _prestart_workers(args, opts)
    try:
        return _run_command(args, opts, warnings_hook)
    finally:
        discard_prestarted()


def _prestart_workers(args, opts) -> None:
    """Start the worker processes of a local scan of at least :data:`MIN_PARALLEL_BLOCKS`
    blocks now, while this process loads the model and prepares the file
    (:func:`cdof.parallel.prestart`)."""
    from .parallel import prestart, resolve_jobs

    if args.scheduler is not None or getattr(args, "resume", False):
        return
    try:
        jobs = resolve_jobs(args.jobs)
        blocks = plan_blocks([parse_vary(v) for v in args.vary])
    except CdofError:
        return  # the preparation reports it
    jobs = local_jobs(jobs, len(blocks))
    if jobs > 1 and os.path.isfile(os.fspath(args.model)):
        loops = None if args.loops is None else os.fspath(args.loops)
        prestart(min(jobs, len(blocks)), warm_worker,
                 (os.fspath(args.model), loops, None if opts.actuated is None else tuple(opts.actuated)))


def _run_command(args, opts, warnings_hook) -> int:
    """:func:`run_command` once the workers are starting."""
    from . import scan_files
    from .printable import printable
    from .scan_command import prepare, summary_lines

    _, axes, loaded = prepare(args, warnings_hook)
    ee = opts.end_effectors[0] if opts.end_effectors else None
    use_limits = not getattr(args, "ignore_limits", False)
    strict = bool(getattr(args, "strict", False))
    lock = scan_files.ScanLock(args.out).acquire() if args.out else None
    try:
        kept = None
        if args.out:
            existing = scan_files.prepare_output(args.out, _identity(args, loaded, axes, opts, use_limits),
                                                 resume=bool(getattr(args, "resume", False)),
                                                 force=bool(getattr(args, "force", False)), spec=loaded.spec,
                                                 loops_path=args.loops)
            if existing is not None:
                kept = read_kept_blocks(args.out, plan_blocks(axes))
        if kept is not None and args.plot:
            raise InputError("--resume with --plot: the kept blocks' points are not read back into memory; "
                             "finish the scan with --resume, then draw it with --plot without --resume")
        summary = scan_in_blocks(args.model, axes, jobs=args.jobs, scheduler=args.scheduler, loops=args.loops,
                                 end_effector=ee, actuated=opts.actuated, at=opts.at, tol=opts.tol, out=args.out,
                                 keep=bool(args.plot), force=True, use_limits=use_limits,
                                 strict=strict, kept=kept)
    finally:
        if lock is not None:
            lock.release()
    for w in summary.warnings:
        if w not in loaded.spec.warnings:
            sys.stderr.write(f"cdof: warning: {printable(w)}\n")
    assert summary.counts is not None
    for line in summary_lines(summary.counts, summary.singular_kinds, summary.transitions, summary.modes,
                              summary.blocks):
        print(line)
    if args.out:
        print(f"points written to {args.out}")
    if args.plot and summary.result is not None:
        from .scan_plot import plot_scan

        plot_scan(summary.result, args.plot, title=f"{args.model}")
        print(f"map drawn in {args.plot}")
    sys.stdout.flush()
    return 0


__all__ = ["BLOCK_TARGET_POINTS", "Block", "BlockOutput", "BlockScanSummary", "ScanJob", "SubAxis", "local_runner",
           "make_job", "merge_results", "plan_blocks", "read_kept_blocks", "run_block", "scan_in_blocks",
           "write_blocks"]
