"""The CSV file of ``cdof scan``: its header, quoting, end marker, resume checks and lock.

Layout (one record per line; fields quoted per RFC 4180 where they hold a comma, a
quote or a line break, so a joint named ``a,b`` keeps every column in place)::

    # cdof scan of four_puu_generic: end-effector platform; P1 = -0.1:0.1:201
    # format: cdof-scan/2
    # model_sha256: 3f1c...          (the model file and its sidecar, byte for byte)
    # options: {"vary": [["P1", -0.1, 0.1, 201]], "at": {}, ...}   (JSON, one line)
    # generic: {...}                 (written with the first block)
    index,located,P1,closed,...       (the column names)
    0,0,-0.1,1,...                    (one row per grid point, block by block)
    201,1,-0.0123,1,...               (one row per located point: index after the grid's)
    # singular point (...): ...       (the located points again, with where they were found)
    # complete                        (written last: the file is whole)

Safety:

* ``--resume`` keeps the rows of a file only when its ``model_sha256`` and its
  ``options`` (grid, ``--at``, actuators, end-effector, tolerances, columns) equal
  this run's; otherwise it refuses, naming what differs;
* a resumed file is rewritten to a temporary file in the same folder and renamed
  over the old one (:mod:`cdof.atomic_files`), so no signal loses the kept rows;
* a lock (``FILE.lock``, held with ``flock`` while the scan runs) refuses a second
  scan on the same file, naming the process that holds it;
* an existing file is overwritten only when it is a scan of the same options (or
  empty), else with ``force``; the model, its sidecar and its meshes never.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import hashlib
import io
import json
import os
import re
import socket
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np

from .atomic_files import atomic_write_text
from .errors import InputError, OutputError
from .printable import printable

FORMAT = "cdof-scan/2"
COMPLETE_MARKER = "# complete"
_PREFIX = {"format": "# format: ", "model_sha256": "# model_sha256: ", "options": "# options: ",
           "generic": "# generic: "}


# ------------------------------------------------------------------ identity
def file_sha256(paths: Iterable[str]) -> str:
    """SHA-256 of the files' bytes, each preceded by its length (so two files never
    hash like their concatenation); a missing path counts as empty."""
    h = hashlib.sha256()
    for p in paths:
        try:
            with open(p, "rb") as f:
                data = f.read()
        except OSError:
            data = b""
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


def model_files(spec, loops_path: str | os.PathLike | None) -> list[str]:
    """The model file and its sidecar (given, or found beside it), the files a scan depends on."""
    from .loading.sidecar import find_sidecar

    files = []
    if spec.source_path:
        files.append(os.fspath(spec.source_path))
        side = os.fspath(loops_path) if loops_path is not None else find_sidecar(spec.source_path)
        if side:
            files.append(side)
    return files


def model_fingerprint(spec, loops_path: str | os.PathLike | None = None) -> str:
    """The ``model_sha256`` of a scan: its files' bytes, or the plain spec for a model
    given as text."""
    files = model_files(spec, loops_path)
    if files:
        return file_sha256(files)
    return hashlib.sha256(repr(spec).encode("utf-8", "backslashreplace")).hexdigest()


@dataclass(frozen=True)
class ScanIdentity:
    """What a scan file was written for: the model's hash and every option that shapes its rows.

    Attributes:
        model_sha256: :func:`model_fingerprint` of the model.
        options: JSON-ready ``{"vary": [[joint, lo, hi, n], ...], "at": {...},
            "actuated": [...], "end_effector": link, "tolerances": {...}, "columns": [...]}``.
    """

    model_sha256: str
    options: dict = field(default_factory=dict)

    def options_json(self) -> str:
        return json.dumps(self.options, sort_keys=True, separators=(", ", ": "), allow_nan=False)

    def differences(self, other: "ScanIdentity") -> list[str]:
        """What differs from ``other`` (the file's identity), in words."""
        out = []
        if self.model_sha256 != other.model_sha256:
            out.append(f"another model (the model file or its sidecar changed: sha256 {other.model_sha256[:12]} "
                       f"there, {self.model_sha256[:12]} here)")
        words = {"vary": "grid (--vary)", "at": "--at", "actuated": "set of actuated joints",
                 "end_effector": "end-effector", "tolerances": "tolerances (--rtol)", "columns": "columns"}
        mine = json.loads(self.options_json())
        for key in sorted(set(mine) | set(other.options)):
            a, b = other.options.get(key), mine.get(key)
            if a == b:
                continue
            what = words.get(key, f"option {key}")
            if isinstance(a, dict) and isinstance(b, dict) and key != "at":
                parts = [f"{k} {_short(a.get(k))} there, {_short(b.get(k))} here"
                         for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
                out.append(f"other {what} ({'; '.join(parts)})")
            else:
                out.append(f"another {what} ({_short(a)} there, {_short(b)} here)")
        return out


def _short(value) -> str:
    text = printable(json.dumps(value))
    return text if len(text) <= 80 else text[:77] + "..."


# ------------------------------------------------------------------ reading
@dataclass
class ExistingScan:
    """A scan file as read back.

    Attributes:
        identity: from its header, or None when it has none (not a cdof scan, or
            written by an older cdof).
        generic: the ``# generic:`` record, or None.
        header: the column names, or None.
        rows: the complete data rows (lists of field texts), in file order.
        complete: the ``# complete`` end marker is there (the scan finished).
        is_scan: the file looks like a cdof scan (its first line says so).
    """

    identity: ScanIdentity | None
    generic: dict | None
    header: list[str] | None
    rows: list[list[str]]
    complete: bool
    is_scan: bool


def _records(text: str) -> tuple[list[str], bool]:
    """Split CSV text into records (a quoted field may hold line breaks); returns the
    records and whether the last one was terminated by a line break."""
    lines = text.split("\n")
    terminated = lines[-1] == ""
    if terminated:
        lines.pop()
    out: list[str] = []
    pending: list[str] = []
    odd = False
    for line in lines:
        pending.append(line)
        if line.count('"') % 2:
            odd = not odd
        if not odd:
            out.append("\n".join(pending))
            pending = []
    if pending:  # an open quote at the end: the last record was cut
        terminated = False
        out.append("\n".join(pending))
    return out, terminated


def _fields(record: str) -> list[str]:
    if '"' not in record:
        return record.split(",")
    return next(csv.reader([record]))


def read_scan(path: str | os.PathLike) -> ExistingScan:
    """Read a scan file (any cdof scan; rows cut by a kill are dropped).

    Raises:
        OutputError: the file cannot be read or is not text.
    """
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            head = f.read(len(b"# cdof scan"))
            if head != b"# cdof scan":  # not a scan: not worth reading a large file
                return ExistingScan(None, None, None, [], False, False)
            raw = head + f.read()
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return ExistingScan(None, None, None, [], False, False)
    except OSError as err:
        raise OutputError(f"cannot read {p}: {err.strerror or err}") from err
    records, terminated = _records(text)
    if records and not terminated:
        records.pop()  # killed while writing the last record
    ident: dict = {}
    generic, header, rows, complete = None, None, [], False
    is_scan = bool(records) and records[0].startswith("# cdof scan")
    for rec in records:
        if rec.startswith("#"):
            if rec == COMPLETE_MARKER:
                complete = True
            for key, prefix in _PREFIX.items():
                if rec.startswith(prefix):
                    ident[key] = rec[len(prefix):]
            continue
        if not rec:
            continue
        fields = _fields(rec)
        if header is None:
            header = fields
        else:
            rows.append(fields)
    identity = None
    try:
        if ident.get("format") == FORMAT and "model_sha256" in ident and "options" in ident:
            identity = ScanIdentity(ident["model_sha256"].strip(), json.loads(ident["options"]))
        if "generic" in ident:
            generic = json.loads(ident["generic"])
    except ValueError:
        identity = None
    return ExistingScan(identity, generic, header, rows, complete, is_scan)


# ------------------------------------------------------------------ checks
def _referenced_files(model_path: str) -> list[str]:
    """Files named inside the model (meshes, includes): ``filename=``, ``file=``, ``<uri>``."""
    try:
        with open(model_path, "rb") as f:
            text = f.read(64 << 20).decode("utf-8", "replace")
    except OSError:
        return []
    found = re.findall(r"""\b(?:filename|file)\s*=\s*["']([^"']+)["']""", text)
    found += re.findall(r"<uri>\s*([^<\s]+)\s*</uri>", text)
    return found


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_not_input(path: str | os.PathLike, option: str, spec, loops_path=None) -> None:
    """Refuse an output path that names the model, its sidecar or a file it references.

    Raises:
        OutputError: naming the option and the input it would overwrite.
    """
    out = os.fspath(path)
    inputs = model_files(spec, loops_path)
    for p in inputs:
        if _same_file(out, p):
            raise OutputError(f"{option} {out} is the model's own file {p}: refusing to overwrite an input; "
                              "name another file")
    if not spec.source_path:
        return
    base = os.path.dirname(os.path.abspath(os.fspath(spec.source_path)))
    real_out = os.path.realpath(out)
    for ref in _referenced_files(os.fspath(spec.source_path)):
        rest = re.sub(r"^(package|model|file)://[^/]*/?", "", ref) if "://" in ref else ref
        if not rest:
            continue
        candidates = [os.path.join(base, rest)] if not os.path.isabs(rest) else [rest]
        tail = os.sep + os.path.normpath(rest).lstrip(os.sep)
        if any(_same_file(out, c) for c in candidates) or real_out.endswith(tail):
            raise OutputError(f"{option} {out} is a file the model uses ({printable(ref)}): refusing to "
                              "overwrite an input; name another file")


def check_writable(path: str | os.PathLike, option: str) -> None:
    """Refuse, before any work, an output path that is a folder or in a folder that
    does not exist or cannot be written."""
    out = os.fspath(path)
    if not out:
        raise OutputError(f"{option}: empty file name")
    if os.path.isdir(out):
        raise OutputError(f"{option} {out} is a folder; name a file in it, e.g. {os.path.join(out, 'scan.csv')}")
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        raise OutputError(f"{option} {out}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {out}: cannot write in folder {folder} (permission denied)")
    if os.path.exists(out) and not os.access(out, os.W_OK):
        raise OutputError(f"{option} {out}: the file is not writable (permission denied)")


_IMAGE_MAGIC = {"png": (b"\x89PNG\r\n\x1a\n",), "pdf": (b"%PDF",), "jpg": (b"\xff\xd8",), "jpeg": (b"\xff\xd8",),
                "webp": (b"RIFF",), "tif": (b"II*\x00", b"MM\x00*"), "tiff": (b"II*\x00", b"MM\x00*"),
                "eps": (b"%!PS",), "ps": (b"%!PS",)}


def check_image_overwrite(path: str | os.PathLike, option: str, image_format: str, force: bool) -> None:
    """Refuse to overwrite an existing file that is not an image of ``image_format``
    (a re-drawn map replaces the old one; anything else needs ``force``)."""
    out = os.fspath(path)
    if force or not os.path.isfile(out) or os.path.getsize(out) == 0:
        return
    with open(out, "rb") as f:
        head = f.read(4096)
    if image_format == "svg":
        ok = b"<svg" in head
    else:
        ok = any(head.startswith(m) for m in _IMAGE_MAGIC.get(image_format, (head[:1],)))
    if not ok:
        raise OutputError(f"{option} {out} exists and is not a {image_format.upper()} image: add --force to "
                          "overwrite it, or give another file")


def check_distinct(paths: dict[str, str | None]) -> None:
    """Refuse two outputs naming the same file (``--out x --plot x``)."""
    given = [(k, v) for k, v in paths.items() if v]
    for i, (k1, v1) in enumerate(given):
        for k2, v2 in given[i + 1:]:
            if _same_file(v1, v2) or os.path.abspath(v1) == os.path.abspath(v2):
                raise OutputError(f"{k1} and {k2} name the same file {v1}; give them different names")


# ------------------------------------------------------------------ lock
class ScanLock:
    """An exclusive lock on a scan file, held while the scan runs.

    ``FILE.lock`` holds the owner's pid and host; it is locked with ``flock``, so a
    lock left by a killed process is free again (no stale locks).
    """

    def __init__(self, path: str | os.PathLike):
        self.target = os.fspath(path)
        self.path = self.target + ".lock"
        self.fd: int | None = None

    def acquire(self) -> "ScanLock":
        fcntl: Any
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: exclusive create
            fcntl = None
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | (0 if fcntl else os.O_EXCL), 0o644)
            except FileExistsError:
                raise OutputError(self._held_message(self._owner())) from None
            except OSError as err:
                raise OutputError(f"--out {self.target}: cannot create its lock file {self.path}: "
                                  f"{err.strerror or err}") from err
            if fcntl is None:
                self.fd = fd
                break
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                if err.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    self.fd = fd  # the filesystem has no locks (some network mounts): go on unlocked
                    break
                os.close(fd)
                raise OutputError(self._held_message(self._owner())) from None
            try:  # the lock file may have been removed and re-made by its last owner
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except OSError:
                same = False
            if same:
                self.fd = fd
                break
            os.close(fd)
        else:
            raise OutputError(f"--out {self.target}: could not lock {self.path}")
        os.ftruncate(self.fd, 0)
        os.write(self.fd, f"{os.getpid()} {socket.gethostname()} cdof scan\n".encode())
        return self

    def _owner(self) -> str:
        try:
            with open(self.path, encoding="utf-8", errors="replace") as f:
                return printable(f.read(200).strip())
        except OSError:
            return ""

    def _held_message(self, owner: str) -> str:
        parts = owner.split()
        who = f"process {parts[0]}" + (f" on {parts[1]}" if len(parts) > 1 else "") if parts else "another process"
        return (f"--out {self.target} is being written by another scan ({who}, lock {self.path}); wait for it "
                "to finish or give another --out")

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        with contextlib.suppress(OSError):
            os.close(self.fd)
        self.fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


# ------------------------------------------------------------------ writing
def format_row(values: Sequence) -> list[str]:
    """Field texts of one row: ints as integers, floats with 17 significant digits
    (they read back to the same double), other values as text."""
    out = []
    for v in values:
        if isinstance(v, (bool,)):
            out.append(str(int(v)))
        elif isinstance(v, int) or (hasattr(v, "dtype") and getattr(v.dtype, "kind", "") in "iub"):
            out.append(str(int(v)))
        elif isinstance(v, float) or (hasattr(v, "dtype") and getattr(v.dtype, "kind", "") == "f"):
            out.append("%.17g" % float(v))
        else:
            out.append(str(v))
    return out


def _quoted(text: str) -> str:
    """``text`` as one CSV field, quoted as :mod:`csv` quotes it (RFC 4180, minimal quoting)."""
    line = _csv_text([[text, ""]])  # two fields: a lone empty field would be written as ""
    return line[:-2]


def format_block(columns: Sequence[np.ndarray]) -> str:
    """The CSV text of a block of rows, given column by column: the same bytes as
    :func:`format_row` on each row written by :mod:`csv` (one record a line).

    Args:
        columns: per column, or per group of columns, an array of the block's rows:
            (B,) or (B, c) (``c`` columns). Integer and bool arrays are written as
            integers, float arrays with 17 significant digits (``%.17g``: ``nan``,
            ``inf``, ``-0`` as Python writes them), any other array as text (``str``
            of each value), quoted where it holds a comma, a quote or a line break.

    Returns:
        The records, each ended by ``\n`` ("" for no rows).

    One ``%``-format string is applied to each row's values (Python floats and ints
    from ``tolist``); a text value is quoted once per distinct value, and a float column
    with few distinct values (grid and held values) is formatted once per value.
    """
    parts: list[str] = []
    lists: list[list] = []
    n = None
    for col in columns:
        arr = np.asarray(col)
        cols = [arr] if arr.ndim == 1 else [arr[:, j] for j in range(arr.shape[1])]
        for c in cols:
            if n is None:
                n = len(c)
            elif len(c) != n:
                raise ValueError(f"format_block: columns of {n} and {len(c)} rows")
            kind = c.dtype.kind
            if kind in "iub":
                parts.append("%d")
                lists.append(c.astype(np.int64).tolist() if kind == "b" else c.tolist())
            elif kind == "f":
                f = np.ascontiguousarray(c, dtype=float)
                distinct, which = np.unique(f.view(np.int64), return_inverse=True)  # bit patterns: -0 is not 0
                if 4 * distinct.size <= f.size:  # a grid or held column: format each value once
                    formatted = np.array(["%.17g" % v for v in distinct.view(np.float64).tolist()], dtype=object)
                    parts.append("%s")
                    lists.append(formatted[which.reshape(-1)].tolist())
                else:
                    parts.append("%.17g")
                    lists.append(f.tolist())
            else:
                cache: dict[str, str] = {}
                texts = []
                for v in c.tolist():
                    t = v if isinstance(v, str) else format_row([v])[0]
                    q = cache.get(t)
                    if q is None:
                        q = cache[t] = _quoted(t)
                    texts.append(q)
                parts.append("%s")
                lists.append(texts)
    if not n:
        return ""
    fmt = ",".join(parts)
    return "\n".join(map(fmt.__mod__, zip(*lists))) + "\n"


def column_names(columns: Sequence[str]) -> list[str]:
    """The header row: names with control characters escaped, so that no line of the
    file (read line by line, as ``grep`` does) starts inside a name."""
    return [printable(c) for c in columns]


def _csv_text(rows: Iterable[Sequence[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


class ScanWriter:
    """Writes one scan file: the header first, then blocks of rows, the end marker last.

    Every write goes to the file at once (flushed per block), so a kill keeps the
    finished blocks; :meth:`start` replaces the file atomically.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        self.fh: io.TextIOWrapper | None = None

    def start(self, comment_lines: Sequence[str], header: Sequence[str] | None = None,
              rows: Sequence[Sequence[str]] = ()) -> None:
        """Replace the file with the header comments (and, when resuming, the column
        names and the kept rows) atomically, then keep it open for appending."""
        text = "".join(c + "\n" for c in comment_lines)
        if header is not None:
            text += _csv_text([column_names(header)]) + _csv_text(rows)
        atomic_write_text(self.path, text, "--out")
        self.fh = open_for_writing(self.path, "a")

    def _write(self, text: str) -> None:
        assert self.fh is not None
        write_and_flush(self.fh, self.path, text)

    def comment(self, text: str) -> None:
        """One ``# ...`` line (control characters in it escaped)."""
        self._write("# " + printable(text) + "\n")

    def raw_comment(self, line: str) -> None:
        """A header comment line written as given (it starts with ``#``; JSON, no line breaks)."""
        self._write(line + "\n")

    def header(self, columns: Sequence[str]) -> None:
        self._write(_csv_text([column_names(columns)]))

    def rows(self, rows: Iterable[Sequence[str]]) -> None:
        self._write(_csv_text(rows))

    def write_text(self, text: str) -> None:
        """Records already formatted (see :func:`format_block`)."""
        self._write(text)

    def finish(self) -> None:
        """Write the end marker, sync to disk and close."""
        self._write(COMPLETE_MARKER + "\n")
        try:
            assert self.fh is not None
            os.fsync(self.fh.fileno())
        except OSError:
            pass
        self.close()

    def close(self) -> None:
        if self.fh is not None:
            with contextlib.suppress(OSError):
                self.fh.close()
            self.fh = None


def header_lines(title: str, identity: ScanIdentity) -> list[str]:
    """The first lines of a scan file: title, format, model hash, options."""
    return ["# " + printable(title), _PREFIX["format"] + FORMAT,
            _PREFIX["model_sha256"] + identity.model_sha256, _PREFIX["options"] + identity.options_json()]


def generic_line(generic: dict) -> str:
    return _PREFIX["generic"] + json.dumps(generic)


# ------------------------------------------------------------------ the decision
def prepare_output(path: str | os.PathLike, identity: ScanIdentity, *, resume: bool, force: bool,
                   spec, loops_path=None) -> ExistingScan | None:
    """Check ``--out`` before a scan; returns the file to resume (None: start afresh).

    Raises:
        OutputError / InputError: the path is an input, a folder, not writable, an
            existing file that is not a scan of these options (without ``force``),
            or a ``--resume`` of a file written for something else.
    """
    out = os.fspath(path)
    check_writable(out, "--out")
    check_not_input(out, "--out", spec, loops_path)
    if not os.path.exists(out):
        return None
    if os.path.getsize(out) == 0 or (force and not resume):
        return None  # nothing to keep: the file is not read (a large old scan costs nothing)
    existing = read_scan(out)
    if resume:
        if existing.identity is None:
            what = "was written by an older cdof (no model hash in its header)" if existing.is_scan else \
                "is not a cdof scan"
            raise InputError(f"--resume: {out} {what}; it cannot be resumed: drop --resume and add --force to "
                             "start over")
        diffs = identity.differences(existing.identity)
        if diffs:
            raise InputError(f"--resume: {out} was written for " + "; ".join(diffs)
                             + ": use the same options, or drop --resume and add --force to start over")
        return existing
    if force:
        return None
    if existing.identity is not None and not identity.differences(existing.identity):
        return None  # the same scan again
    if existing.identity is not None:
        why = "a cdof scan for " + "; ".join(identity.differences(existing.identity))
    elif existing.is_scan:
        why = "a scan written by an older cdof"
    else:
        why = "not a cdof scan"
    raise OutputError(f"--out {out} exists and is {why}: add --force to overwrite it, or give another --out")




def open_for_writing(path: str, mode: str) -> Any:
    """The scan file ``path`` opened to append (``"a"``) or rewrite (``"w"``), UTF-8, no
    newline translation; an error is one :class:`OutputError` naming the file."""
    try:
        return open(path, mode, encoding="utf-8", newline="")
    except OSError as err:
        raise OutputError(f"cannot write --out {path}: {err.strerror or err}") from err


def write_and_flush(fh: Any, path: str, text: str) -> None:
    """Write ``text`` to the scan file and flush it; a write error (a full disk, ``ulimit -f``)
    is one :class:`OutputError` naming the file and ``--resume``."""
    try:
        fh.write(text)
        fh.flush()
    except OSError as err:
        raise OutputError(f"cannot write --out {path}: {err.strerror or err}; the file is incomplete "
                          "(no '# complete' line): free the space and run again with --resume") from err


# ------------------------------------------------------------------ one object for scanning.py
class ScanOutput:
    """Everything :func:`cdof.scanning.scan` does with its ``out`` file, in order:

    ``open`` (checks, lock, the file to resume) -> ``kept_rows`` -> ``begin`` ->
    ``generic`` / ``rows`` per block -> ``comment`` -> ``finish``; ``close`` always.

    Args:
        path: the ``--out`` file.
        identity: what this scan is (model hash and options).
        header: the column names.
        title: the first line's text.
    """

    def __init__(self, path: str | os.PathLike, identity: ScanIdentity, header: Sequence[str], title: str):
        self.path = os.fspath(path)
        self.identity = identity
        self.header = list(header)
        self.title = title
        self.lock: ScanLock | None = None
        self.existing: ExistingScan | None = None
        self.writer = ScanWriter(self.path)

    @classmethod
    def open(cls, path: str | os.PathLike, *, spec, loops_path, options: dict, header: Sequence[str], title: str,
             resume: bool, force: bool) -> "ScanOutput":
        """Check ``path`` (writable, not an input, not another scan's or a foreign file
        without ``force``, ``resume`` of the same scan), take its lock, read what to resume.

        Raises:
            OutputError / InputError: see :func:`prepare_output` and :class:`ScanLock`.
        """
        identity = ScanIdentity(model_fingerprint(spec, loops_path), options)
        self = cls(path, identity, header, title)
        check_writable(self.path, "--out")
        check_not_input(self.path, "--out", spec, loops_path)
        self.lock = ScanLock(self.path).acquire()
        try:
            self.existing = prepare_output(self.path, identity, resume=resume, force=force, spec=spec,
                                           loops_path=loops_path)
        except BaseException:
            self.close()
            raise
        return self

    def kept_rows(self, block_sizes: Sequence[int], order: Sequence[int]) -> tuple[list[list[str]], dict | None]:
        """The rows of the resumed file to keep (whole blocks only) and its ``generic``.

        Args:
            block_sizes: points per block, in computing order.
            order: the grid index of every point in computing order.

        Raises:
            InputError: a kept row is not the point expected there (an edited file).
        """
        ex = self.existing
        if ex is None or ex.generic is None:
            return [], None
        n = 0
        for size in block_sizes:
            if n + size > len(ex.rows):
                break
            n += size
        rows = ex.rows[:n]
        for j, row in enumerate(rows):
            if len(row) != len(self.header) or row[0] != str(int(order[j])):
                self.close()
                raise InputError(f"--resume: {self.path}: row {j + 1} is not point {int(order[j])} of this scan "
                                 "(the file was edited or is corrupt): drop --resume and add --force")
        self._kept, self._generic = rows, ex.generic
        return rows, ex.generic

    def begin(self) -> None:
        """(Re)write the file atomically: the header, and the kept rows when resuming."""
        head = header_lines(self.title, self.identity)
        kept, generic = getattr(self, "_kept", []), getattr(self, "_generic", None)
        if generic is not None:
            self.writer.start(head + [generic_line(generic)], self.header, kept)
        else:
            self.writer.start(head)

    def generic(self, generic: dict) -> None:
        """The ``# generic:`` record and the column names (written with the first block)."""
        self.writer.raw_comment(generic_line(generic))
        self.writer.header(self.header)

    def rows(self, rows: Iterable[Sequence]) -> None:
        """One block of rows (values formatted by :func:`format_row`)."""
        self.writer.rows(format_row(r) for r in rows)

    def block(self, columns: Sequence[np.ndarray]) -> None:
        """One block of rows given column by column (see :func:`format_block`)."""
        self.writer.write_text(format_block(columns))

    def comment(self, text: str) -> None:
        self.writer.comment(text)

    def finish(self) -> None:
        """The end marker: the file is complete."""
        self.writer.finish()

    def close(self) -> None:
        """Close the file and release the lock (also after an error or a signal)."""
        self.writer.close()
        if self.lock is not None:
            self.lock.release()
            self.lock = None


class MemoryOutput(ScanOutput):
    """A :class:`ScanOutput` whose file is a string in memory (:attr:`text`): the scan of one
    block of a block scan, sent back whole (no file, no lock, nothing to resume).

    Give a fresh one as ``out`` to :func:`cdof.scanning.scan`; read :attr:`text` after.
    """

    def __init__(self):
        self.buffer = io.StringIO()
        self.existing = None
        self.lock = None

    def start(self, identity: ScanIdentity, header: Sequence[str], title: str) -> "MemoryOutput":
        self.identity, self.header, self.title = identity, list(header), title
        self.writer = _MemoryWriter(self.buffer)
        return self

    @property
    def text(self) -> str:
        return self.buffer.getvalue()


class _MemoryWriter(ScanWriter):
    """A :class:`ScanWriter` into a string buffer."""

    def __init__(self, buffer: io.StringIO):
        self.path = "<memory>"
        self.fh = None
        self.buffer = buffer

    def start(self, comment_lines: Sequence[str], header: Sequence[str] | None = None,
              rows: Sequence[Sequence[str]] = ()) -> None:
        text = "".join(c + "\n" for c in comment_lines)
        if header is not None:
            text += _csv_text([column_names(header)]) + _csv_text(rows)
        self.buffer.seek(0)
        self.buffer.truncate()
        self.buffer.write(text)

    def _write(self, text: str) -> None:
        self.buffer.write(text)

    def finish(self) -> None:
        self._write(COMPLETE_MARKER + "\n")

    def close(self) -> None:
        pass


__all__ = ["COMPLETE_MARKER", "MemoryOutput", "ExistingScan", "FORMAT", "ScanIdentity", "ScanLock", "ScanOutput", "ScanWriter",
           "check_distinct", "check_image_overwrite", "check_not_input", "check_writable", "file_sha256", "format_block", "format_row", "generic_line",
           "header_lines", "model_files", "model_fingerprint", "prepare_output", "read_scan"]
