"""Scan files are never wrong or lost (issue 10, items 6-11; issue 11, item 12).

Each test attacks one way a scan file could be wrong, mixed, truncated or overwrite
an input, through the command line (``main``) or the library (``cdof.scan``), and
reads the file back with Python's own ``csv`` module, not cdof's reader.
"""

from __future__ import annotations

import csv
import io
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cdof.scanning as scan_module
from cdof.cli import main
from cdof.scan_files import read_scan
from cdof.scanning import scan
from conftest import ROBOTS, ROOT, robot

VARY = ["P1=-0.05:0.05:12", "P2=-0.05:0.05:15"]
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "src")}


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def copy_robot(tmp_path: Path, name: str, replace: dict[str, str] | None = None) -> Path:
    """A copy of a shipped robot (URDF and sidecar) in tmp_path, with text substitutions."""
    for ext in ("urdf", "yaml"):
        text = (ROBOTS / f"{name}.{ext}").read_text()
        for old, new in (replace or {}).items():
            text = text.replace(old, new)
        (tmp_path / f"{name}.{ext}").write_text(text)
    return tmp_path / f"{name}.urdf"


def data_rows(path: Path) -> list[dict]:
    """The data rows of a scan CSV, parsed by the standard library."""
    text = "".join(line for line in io.StringIO(path.read_text(), newline="") if not line.startswith("#"))
    return list(csv.DictReader(io.StringIO(text, newline="")))


def killed_scan(path: Path, model=None, after: int = 120, vary=VARY):
    """A scan of ``model`` into ``path`` stopped after ``after`` points (a kill between blocks)."""

    class Killed(Exception):
        pass

    def stop(done, total):
        if done >= after:
            raise Killed

    with pytest.raises(Killed):
        scan(model or robot("three_upu"), vary, out=path, progress=False, on_block=stop)


@pytest.fixture
def small_blocks(monkeypatch):
    monkeypatch.setattr(scan_module, "BLOCK_POINTS", 60)


# ------------------------------------------------------------------ 10.6 resume checks
@pytest.mark.parametrize("change, needle", [
    (["--vary", "P1=-0.05:0.05:10", "--vary", "P2=-0.05:0.05:15"], "grid"),
    (["--vary", "P1=-0.05:0.05:12", "--vary", "P2=-0.05:0.05:15", "--at", "P3=0.01"], "--at"),
    (["--vary", "P1=-0.05:0.05:12", "--vary", "P2=-0.05:0.05:15", "--rtol", "1e-4"], "rank_rtol"),
    (["--vary", "P1=-0.05:0.05:12", "--vary", "P2=-0.05:0.05:15", "--actuated", "P1,P2"], "actuated"),
])
def test_resume_refuses_other_options(tmp_path, capsys, small_blocks, change, needle):
    out = tmp_path / "part.csv"
    killed_scan(out)
    before = out.read_bytes()
    code, _, err = run(capsys, "scan", robot("three_upu"), *change, "--out", out, "--resume")
    assert code == 2
    assert err.startswith("cdof: error: --resume:") and needle in err and len(err.splitlines()) == 1
    assert out.read_bytes() == before  # nothing touched


def test_resume_refuses_a_changed_model(tmp_path, capsys, small_blocks):
    model = copy_robot(tmp_path, "three_upu")
    out = tmp_path / "part.csv"
    killed_scan(out, model)
    sidecar = model.with_suffix(".yaml")
    sidecar.write_text(sidecar.read_text() + "\n# edited\n")  # same names, other bytes
    code, _, err = run(capsys, "scan", model, *sum((["--vary", v] for v in VARY), []), "--out", out, "--resume")
    assert code == 2 and "another model" in err and "sha256" in err


def test_resume_refuses_a_file_of_another_grid_with_the_same_columns(tmp_path, capsys):
    """The break reported: a 100x100 resume of a 200x200 file exited 0 with the old grid's rows."""
    out = tmp_path / "a.csv"
    code, _, _ = run(capsys, "scan", robot("three_upu"), "--vary", "P1=-0.05:0.05:8", "--vary", "P2=-0.05:0.05:8",
                     "--out", out)
    assert code == 0
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=-0.05:0.05:5", "--vary",
                       "P2=-0.05:0.05:5", "--out", out, "--resume")
    assert code == 2 and "grid" in err


def test_header_records_model_hash_and_options(tmp_path, capsys):
    import hashlib

    out = tmp_path / "a.csv"
    assert run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.05:3", "--out", out)[0] == 0
    head = [l for l in out.read_text().splitlines() if l.startswith("#")]
    h = hashlib.sha256()
    for p in (robot("three_upu"), ROBOTS / "three_upu.yaml"):  # independent: the bytes of both files
        data = p.read_bytes()
        h.update(len(data).to_bytes(8, "little") + data)
    assert f"# model_sha256: {h.hexdigest()}" in head
    opts = next(l for l in head if l.startswith("# options: "))
    assert '"vary": [["P1", 0.0, 0.05, 3]]' in opts and '"end_effector": "platform"' in opts


# ------------------------------------------------------------------ 10.7 atomic
class Interrupted(BaseException):
    """Stands for a signal arriving (KeyboardInterrupt-like: not an Exception)."""


def test_resume_never_loses_the_kept_rows(tmp_path, monkeypatch, small_blocks):
    """Interrupt the resume at its first write to --out: the kept rows must all still be there.

    (cdof used to truncate --out and then write the kept rows back: a signal in that
    window left an empty file.)"""
    out = tmp_path / "part.csv"
    killed_scan(out)
    kept = len(data_rows(out))
    assert kept >= 60
    real_open = open

    def interrupting_open(file, mode="r", *a, **k):
        fh = real_open(file, mode, *a, **k)
        if os.fspath(file) == os.fspath(out) and any(c in mode for c in "wa"):
            def write(_text):
                raise Interrupted
            fh.write = write
        return fh

    for mod in (scan_module, sys.modules["cdof.scan_files"]):
        monkeypatch.setattr(mod, "open", interrupting_open, raising=False)
    with pytest.raises(Interrupted):
        scan(robot("three_upu"), VARY, out=out, resume=True, progress=False)
    monkeypatch.undo()
    assert len(data_rows(out)) >= kept
    assert sorted(os.listdir(tmp_path)) == ["part.csv"]  # no temporary file, no lock left


def test_interrupted_rewrite_leaves_the_old_file(tmp_path, monkeypatch, small_blocks):
    out = tmp_path / "part.csv"
    killed_scan(out)
    before = out.read_bytes()

    def interrupted_fsync(fd):
        raise Interrupted

    monkeypatch.setattr(os, "fsync", interrupted_fsync)
    with pytest.raises(Interrupted):
        scan(robot("three_upu"), VARY, out=out, resume=True, progress=False)
    monkeypatch.undo()
    assert out.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["part.csv"]


def _limited(nbytes: int):
    def pre():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return pre


def test_html_on_a_full_disk_leaves_no_file(tmp_path):
    """``ulimit -f`` stands for a full disk: the page (about 1 MB) cannot be written whole."""
    page = tmp_path / "page.html"
    p = subprocess.run([sys.executable, "-m", "cdof", "view", str(robot("planar_four_bar")), "--html", str(page)],
                       env=ENV, capture_output=True, text=True, preexec_fn=_limited(200_000), timeout=300)
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith("cdof: error: cannot write --html") and str(page) in p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.splitlines()) == 1
    assert os.listdir(tmp_path) == []  # neither a 0-byte / truncated page nor a temporary file


def test_plot_is_written_atomically(tmp_path, capsys):
    png = tmp_path / "map.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n old map")
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=-0.05:0.05:9", "--plot", png)
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert os.listdir(tmp_path) == ["map.png"]


# ------------------------------------------------------------------ 10.8 lock
def test_second_scan_on_the_same_out_is_refused_naming_the_process(tmp_path):
    out = tmp_path / "a.csv"
    cmd = [sys.executable, "-m", "cdof", "scan", str(robot("three_upu")), "--vary", "P1=-0.3:0.25:400",
           "--vary", "P2=-0.3:0.25:500", "--out", str(out)]
    first = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lock = Path(str(out) + ".lock")
        t0 = time.time()
        while not (lock.exists() and lock.read_text().strip()) and time.time() - t0 < 120:
            time.sleep(0.05)
        assert lock.exists(), "the first scan never took its lock"
        second = subprocess.run(cmd[:-2] + ["--out", str(out)], env=ENV, capture_output=True, text=True, timeout=120)
        assert first.poll() is None, "the first scan finished too early for the test"
        assert second.returncode == 2
        assert f"process {first.pid}" in second.stderr and "a.csv" in second.stderr
        assert len(second.stderr.splitlines()) == 1
    finally:
        first.kill()
        first.wait()
    # a killed scan leaves no stale lock: the next one on that file runs
    small = cmd[:5] + ["--vary", "P1=0:0.05:3", "--out", str(out), "--force"]
    p = subprocess.run(small, env=ENV, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert read_scan(out).complete and not Path(str(out) + ".lock").exists()


# ------------------------------------------------------------------ 10.9 inputs
@pytest.mark.parametrize("option, target", [("--out", "model"), ("--out", "sidecar"), ("--out", "mesh"),
                                            ("--plot", "mesh")])
def test_outputs_never_overwrite_inputs(tmp_path, capsys, option, target):
    model = copy_robot(tmp_path, "planar_four_bar", {
        '<link name="coupler">': '<link name="coupler"><visual><geometry><mesh filename="package://arm/meshes/c.stl"/>'
                                 '</geometry></visual>'})
    mesh = tmp_path / "arm" / "meshes" / ("c.stl" if option == "--out" else "c.png")
    if option == "--plot":
        model.write_text(model.read_text().replace("c.stl", "c.png"))
    mesh.parent.mkdir(parents=True)
    mesh.write_bytes(b"solid c\nendsolid c\n")
    path = {"model": model, "sidecar": model.with_suffix(".yaml"), "mesh": mesh}[target]
    before = path.read_bytes()
    code, _, err = run(capsys, "scan", model, "--vary", "A=0.1:0.2:3", option, path, "--force")
    assert code == 2 and "refusing to overwrite an input" in err, err
    assert path.read_bytes() == before


def test_html_never_overwrites_the_model(tmp_path, capsys):
    model = copy_robot(tmp_path, "planar_four_bar")
    before = model.read_bytes()
    code, _, err = run(capsys, "view", model, "--html", model, "--force")
    assert code == 2 and "refusing to overwrite an input" in err
    assert model.read_bytes() == before


def test_existing_file_that_is_not_a_scan_needs_force(tmp_path, capsys):
    notes = tmp_path / "notes.csv"
    notes.write_text("my,own,data\n1,2,3\n")
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.05:3", "--out", notes)
    assert code == 2 and "--force" in err and "not a cdof scan" in err
    assert notes.read_text() == "my,own,data\n1,2,3\n"
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.05:3", "--out", notes, "--force")
    assert code == 0, err
    assert len(data_rows(notes)) == 3


def test_scan_of_other_options_needs_force_the_same_scan_does_not(tmp_path, capsys):
    out = tmp_path / "a.csv"
    assert run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.05:3", "--out", out)[0] == 0
    assert run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.05:3", "--out", out)[0] == 0
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.05:4", "--out", out)
    assert code == 2 and "--force" in err and "grid" in err
    assert len(data_rows(out)) == 3


def test_html_overwrites_only_its_own_pages(tmp_path, capsys):
    page = tmp_path / "report.html"
    page.write_text("<html>my notes</html>")
    code, _, err = run(capsys, "view", robot("planar_four_bar"), "--html", page)
    assert code == 2 and "--force" in err
    assert page.read_text() == "<html>my notes</html>"


# ------------------------------------------------------------------ 10.10 end marker
def test_complete_marker_is_written_last_and_missing_when_killed(tmp_path, small_blocks):
    full, part = tmp_path / "full.csv", tmp_path / "part.csv"
    scan(robot("three_upu"), VARY, out=full, progress=False)
    assert full.read_text().endswith("\n# complete\n")
    killed_scan(part)
    assert "# complete" not in part.read_text()
    assert not read_scan(part).complete and read_scan(full).complete
    scan(robot("three_upu"), VARY, out=part, resume=True, progress=False)
    assert part.read_text() == full.read_text()


def test_scan_stopped_by_ulimit_says_so_and_resumes(tmp_path):
    out = tmp_path / "a.csv"
    cmd = [sys.executable, "-m", "cdof", "scan", str(robot("three_upu")), "--vary", "P1=-0.05:0.05:40",
           "--vary", "P2=-0.05:0.05:300", "--out", str(out)]
    p = subprocess.run(cmd, env=ENV, capture_output=True, text=True, preexec_fn=_limited(1_000_000), timeout=600)
    assert p.returncode == 2, p.stderr
    assert "a.csv" in p.stderr and "--resume" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not read_scan(out).complete and "# complete" not in out.read_text()
    p = subprocess.run(cmd + ["--resume"], env=ENV, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert out.read_text().endswith("# complete\n") and len(data_rows(out)) == 12_000


# ------------------------------------------------------------------ 10.11 CSV
def test_csv_quotes_odd_joint_names(tmp_path, capsys):
    model = copy_robot(tmp_path, "planar_four_bar", {'name="A"': 'name="a,b &quot;q&quot;"'})
    out = tmp_path / "a.csv"
    code, _, err = run(capsys, "scan", model, "--vary", 'a,b "q"=0.1:0.2:3', "--out", out)
    assert code == 0, err
    rows = data_rows(out)
    assert len(rows) == 3
    assert all(len(r) == len(rows[0]) and None not in r for r in rows)  # no shifted columns
    for r, v in zip(rows, (0.1, 0.15, 0.2)):
        assert float(r['a,b "q"']) == pytest.approx(v) and float(r['x_a,b "q"']) == pytest.approx(v)
        assert r["closed"] == "1" and r["mobility"] == "1"


def test_newline_in_a_name_cannot_forge_report_lines(tmp_path, capsys):
    model = copy_robot(tmp_path, "planar_four_bar")
    model.write_text(model.read_text().replace('"coupler"', '"coupler&#10;M = 6 (forged)"'))
    side = model.with_suffix(".yaml")
    side.write_text(side.read_text().replace("end_effector: coupler", 'end_effector: "coupler\\nM = 6 (forged)"'))
    code, out, err = run(capsys, "check", model)
    assert code == 0, err
    assert not any(line.startswith("M = 6") for line in out.splitlines())
    assert "coupler\\nM = 6 (forged)" in out.splitlines()[0]
    csvp = tmp_path / "a.csv"
    code, _, err = run(capsys, "scan", model, "--vary", "A=0.1:0.2:3", "--out", csvp)
    assert code == 0, err
    assert not any(line.startswith("M = 6") for line in csvp.read_text().splitlines())


# ------------------------------------------------------------------ 11.12, 10.16
def test_summary_counts_located_singular_points(capsys):
    code, out, _ = run(capsys, "scan", robot("three_upu"), "--vary", "P1=-0.6:0.2:81")
    assert code == 0
    res = scan(robot("three_upu"), ["P1=-0.6:0.2:81"], progress=False)
    located = [p for p in res.singular_points if p["kinds"] != ["near-singular"]]
    assert located, "the workspace boundary of this line is a located singular point"
    assert f"{len(located)} singular point(s) located" in out.splitlines()[0]


def test_plot_extension_checked_before_the_scan(tmp_path, capsys, monkeypatch):
    def no_scan(*a, **k):
        raise AssertionError("the scan ran before --plot was checked")

    monkeypatch.setattr(scan_module, "scan", no_scan)
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.1:3", "--plot", tmp_path / "x.txt")
    assert code == 2 and "--plot" in err and "x.txt" in err


@pytest.mark.parametrize("out", ["missing_folder/a.csv", "."])
def test_unwritable_out_checked_before_the_scan(tmp_path, capsys, monkeypatch, out):
    monkeypatch.setattr(scan_module, "scan", lambda *a, **k: pytest.fail("scanned"))
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.1:3", "--out", tmp_path / out)
    assert code == 2 and "--out" in err and "could not analyse" not in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_read_only_folder_is_named(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    code, _, err = run(capsys, "scan", robot("three_upu"), "--vary", "P1=0:0.1:3", "--out", ro / "a.csv")
    assert code == 2 and "permission denied" in err and "ro" in err


def test_shutil_copy_of_a_scan_resumes(tmp_path, small_blocks):
    """A scan file moved to another folder stays resumable (nothing machine-specific in it)."""
    a = tmp_path / "a.csv"
    killed_scan(a)
    (tmp_path / "elsewhere").mkdir()
    b = tmp_path / "elsewhere" / "b.csv"
    shutil.copy(a, b)
    res = scan(robot("three_upu"), VARY, out=b, resume=True, progress=False)
    assert res.closed.all() and read_scan(b).complete


def test_newline_in_a_joint_name_cannot_fake_the_end_marker(tmp_path, capsys, small_blocks):
    """A joint named "A<newline># complete": read line by line (as grep does), the file of a
    killed scan must still have no '# complete' line."""
    model = copy_robot(tmp_path, "planar_four_bar", {'name="A"': 'name="A&#10;# complete"'})
    out = tmp_path / "a.csv"
    killed_scan(out, model, after=60, vary=["A\n# complete=0.1:0.3:300"])
    assert "# complete" not in out.read_text().splitlines()
    assert not read_scan(out).complete
    rows = data_rows(out)
    assert rows and "A\\n# complete" in rows[0] and float(rows[0]["x_A\\n# complete"]) == pytest.approx(0.1)


@pytest.mark.parametrize("edit", ["swap_rows", "not_a_number"])
def test_resume_refuses_an_edited_file(tmp_path, capsys, small_blocks, edit):
    out = tmp_path / "part.csv"
    killed_scan(out)
    lines = out.read_text().split("\n")
    first = next(i for i, l in enumerate(lines) if l[:1].isdigit())
    if edit == "swap_rows":
        lines[first], lines[first + 1] = lines[first + 1], lines[first]
    else:
        lines[first] = lines[first].replace(",1,", ",x,", 1)
    out.write_text("\n".join(lines))
    code, _, err = run(capsys, "scan", robot("three_upu"), *sum((["--vary", v] for v in VARY), []), "--out", out,
                       "--resume")
    assert code == 2 and "--resume" in err and "edited" in err and len(err.splitlines()) == 1
    assert not Path(str(out) + ".lock").exists()


def _oracle_csv(columns) -> str:
    """The rows formatted one by one and written by the standard library's csv module
    (the per-row path the block formatter replaces)."""
    import numpy as np

    flat = []
    for c in columns:
        c = np.asarray(c)
        flat += [c] if c.ndim == 1 else [c[:, j] for j in range(c.shape[1])]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for j in range(len(flat[0])):
        row = []
        for f in flat:
            v = f[j]
            if f.dtype.kind in "iub":
                row.append(str(int(v)))
            elif f.dtype.kind == "f":
                row.append("%.17g" % float(v))
            else:
                row.append(str(v))
        w.writerow(row)
    return buf.getvalue()


def test_block_formatter_equals_per_row_csv_on_hostile_values():
    import numpy as np

    from cdof.scan_files import format_block

    hostile = np.array([np.nan, np.inf, -np.inf, -0.0, 0.0, 1e-300, -1e-300, 5e-324, 1.7976931348623157e308,
                        0.1, 1 / 3, -2.5e17, 123456789012345678.0, 1e16, 1e-5])
    n = len(hostile)
    texts = np.array(['a,b', 'say "hi"', "line\nbreak", "", "plain", "cr\r\nhere", " lead", "trail ",
                      '"', ",", "3T+2R", "no-closure", "ünïcode", "a%sb%%", "tab\tx"], dtype=object)
    rng = np.random.default_rng(7)
    cols = [np.arange(n) * 10 ** 12, np.array([0, 1] * 7 + [1]), hostile, texts,
            np.array([True, False] * 7 + [True]), rng.standard_normal((n, 3)) * 10.0 ** rng.integers(-300, 300, (n, 3)),
            texts[::-1].copy(), np.full(n, -1, dtype=np.int32), np.stack([hostile[::-1], hostile], axis=1)]
    text = format_block(cols)
    assert text == _oracle_csv(cols)
    back = list(csv.reader(io.StringIO(text, newline="")))
    assert len(back) == n and all(len(r) == 1 + 1 + 1 + 1 + 1 + 3 + 1 + 1 + 2 for r in back)
    for r, want in zip(back, hostile):
        got = float(r[2])
        assert (np.isnan(got) and np.isnan(want)) or (got == want and np.signbit(got) == np.signbit(want))
    assert [r[3] for r in back] == list(texts)
    assert format_block([np.zeros(0), np.zeros((0, 2))]) == ""


def test_scan_file_rows_equal_the_per_row_formatting(tmp_path):
    """A whole scan file's rows, re-formatted one by one from their parsed values, give the same bytes."""
    out = tmp_path / "a.csv"
    scan(robot("three_upu"), ["P2=-0.45:0.3:30"], out=out, progress=False)
    lines = [line for line in out.read_text().splitlines(keepends=True) if not line.startswith("#")]
    rows = list(csv.reader(io.StringIO("".join(lines[1:]), newline="")))
    header = next(csv.reader([lines[0]]))
    text_cols = {header.index("motion_pattern"), header.index("singularity")}
    float_cols = {i for i, h in enumerate(header) if h in ("P2", "residual", "distance") or h.startswith("x_")}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        w.writerow([v if i in text_cols else ("%.17g" % float(v) if i in float_cols else str(int(v)))
                    for i, v in enumerate(r)])
    assert buf.getvalue() == "".join(lines[1:])


# ------------------------------------------------------------------ issue 12: every core, block resume
BLOCK_GRID = ["--vary", "P1=-0.03:0.03:3", "--vary", "P2=-0.03:0.03:4100"]  # 3 blocks of one P1 row each


@pytest.fixture(scope="module")
def block_files(tmp_path_factory):
    """The same grid scanned by ``cdof scan`` with no --jobs (every core) and with --jobs 1."""
    d = tmp_path_factory.mktemp("blocks")
    files = {}
    for name, extra in (("default", []), ("one", ["--jobs", "1"])):
        p = subprocess.run([sys.executable, "-m", "cdof", "scan", str(robot("three_upu")), *BLOCK_GRID,
                            "--out", str(d / f"{name}.csv"), *extra], env=ENV, capture_output=True, text=True,
                           timeout=900)
        assert p.returncode == 0, p.stderr
        files[name] = (d / f"{name}.csv", p.stdout)
    return files


def test_scan_uses_every_core_and_writes_the_file_of_one_job(block_files):
    (a, out_a), (b, out_b) = block_files["default"], block_files["one"]
    assert a.read_bytes() == b.read_bytes()
    assert out_a.replace(str(a), "") == out_b.replace(str(b), "")
    assert out_a.startswith("12300 points in 3 blocks: 12300 closed")
    assert [int(r["index"]) for r in data_rows(a)] == list(range(12300))


@pytest.mark.parametrize("cut", ["after_block", "mid_row", "before_marker", "complete"])
def test_block_scan_resumes_into_the_same_file(block_files, tmp_path, capsys, cut):
    """A block scan killed after a block (with a row cut by the kill), or before its end
    marker, or already complete, is finished by ``--resume`` into the same bytes; the
    kept blocks are not computed again."""
    import cdof.scan_blocks as sb

    full, _ = block_files["one"]
    text = full.read_text()
    first_record = text.index("\n# block 0: ") + 1
    end_first = text.index("\n", first_record) + 1
    part = tmp_path / "part.csv"
    if cut == "after_block":
        part.write_text(text[:end_first])
    elif cut == "mid_row":
        part.write_text(text[:end_first] + text[end_first:end_first + 40])
    elif cut == "before_marker":
        assert text.endswith("\n# complete\n")
        part.write_text(text[:-len("# complete\n")])
    else:
        part.write_text(text)
    ran = []
    real = sb.run_block

    def counting(job, block, keep=True):
        ran.append(block.number)
        return real(job, block, keep)

    sb_run_block_task = sb.run_block_task
    try:
        sb.run_block = counting
        code = main(["scan", str(robot("three_upu")), *BLOCK_GRID, "--out", str(part), "--resume", "--jobs", "1"])
    finally:
        sb.run_block = real
        sb.run_block_task = sb_run_block_task
    out = capsys.readouterr().out
    assert code == 0
    assert part.read_bytes() == full.read_bytes()
    assert ran == {"after_block": [1, 2], "mid_row": [1, 2], "before_marker": [], "complete": []}[cut]
    assert out.startswith("12300 points in 3 blocks: 12300 closed")


def test_block_scan_resume_refuses_an_edited_block(block_files, tmp_path, capsys):
    full, _ = block_files["one"]
    lines = full.read_text().split("\n")
    first = next(i for i, line in enumerate(lines) if line[:1].isdigit())
    lines[first], lines[first + 1] = lines[first + 1], lines[first]
    part = tmp_path / "part.csv"
    part.write_text("\n".join(lines))
    code, _, err = run(capsys, "scan", robot("three_upu"), *BLOCK_GRID, "--out", part, "--resume", "--jobs", "1")
    assert code == 2 and "--resume" in err and "edited" in err and len(err.splitlines()) == 1


def test_block_scan_with_located_rows_resumes_on_two_processes(tmp_path, capsys):
    """Across the 3-UPU's workspace boundary (located singular points and mode transitions in
    every block): killed after its first block and resumed on two processes, or killed in the
    middle of its located rows and resumed, the file is the uninterrupted one."""
    grid = ["--vary", "P1=-0.03:0.03:3", "--vary", "P2=-0.45:0.3:4100"]
    full = tmp_path / "full.csv"
    assert main(["scan", str(robot("three_upu")), *grid, "--out", str(full), "--jobs", "1"]) == 0
    said = capsys.readouterr().out
    text = full.read_text()
    located = [r for r in data_rows(full) if r["located"] == "1"]
    assert len(located) >= 4 and [int(r["index"]) for r in located] == list(range(12300, 12300 + len(located)))
    part = tmp_path / "part.csv"
    end_first = text.index("\n", text.index("\n# block 0: ") + 1) + 1
    for cut, jobs in ((end_first, "2"), (text.index("\n12301,1,") + 7, "1")):
        part.write_text(text[:cut])
        assert main(["scan", str(robot("three_upu")), *grid, "--out", str(part), "--resume", "--jobs", jobs]) == 0
        assert part.read_bytes() == full.read_bytes()
        assert capsys.readouterr().out.replace(str(part), "") == said.replace(str(full), "")


def test_block_formatter_columns_of_few_values_are_exact():
    """Grid and held columns (few distinct values, formatted once per value) give the same
    bytes as per-row CSV, with -0 kept apart from 0 and every NaN written as nan."""
    import numpy as np

    from cdof.scan_files import format_block

    rng = np.random.default_rng(3)
    values = np.array([-0.0, 0.0, np.nan, -np.nan, 0.1, 1 / 3, -0.05, 5e-324, np.inf])
    few = values[rng.integers(0, len(values), 400)]
    grid = np.repeat(np.linspace(-0.05, 0.05, 20), 20)
    cols = [few, np.stack([grid, grid[::-1]], axis=1), rng.standard_normal(400), few[::-1].copy()]
    text = format_block(cols)
    assert text == _oracle_csv(cols)
    back = list(csv.reader(io.StringIO(text, newline="")))
    for r, want in zip(back, few):
        got = float(r[0])
        assert (np.isnan(got) and np.isnan(want)) or (got == want and np.signbit(got) == np.signbit(want))
