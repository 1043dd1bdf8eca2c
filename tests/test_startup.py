"""Start-up of ``cdof check`` (issue 12): what a check imports, and the one-shot exit.

No timing here (benchmarks/startup.py measures it): these tests fail when a heavy or
unrelated module creeps back onto the check path, or when the fast exit of a one-shot
check loses output or the exit status.
"""

from __future__ import annotations

import gc
import json
import os
import shutil
import subprocess
import sys

import pytest

from conftest import ROBOTS, ROOT

#: Never needed to check a model: optional features, other subcommands, other formats.
NEVER = ("scipy", "trimesh", "yourdfpy", "matplotlib", "distributed", "dask", "numba", "meshcat", "mujoco",
         "cdof.scanning", "cdof.scan_files", "cdof.scan_blocks", "cdof.scan_command", "cdof.scan_dask",
         "cdof.scan_plot", "cdof.parallel", "cdof.batch_check", "cdof.viewer", "cdof.redundancy_fixes",
         "cdof.urdf_writer", "cdof.actuator_sets", "cdof.loading.mjcf", "cdof.loading.sdf")


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # buffered, as a user's pipe
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src")] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


def _modules_after(argv: list[str]) -> tuple[int, set[str]]:
    """Exit status of ``cdof.cli.main(argv)`` run in a fresh interpreter, and the modules it imported."""
    code = ("import sys\n"
            "before = set(sys.modules)\n"
            "import contextlib, io\n"
            "from cdof import cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    status = cli.main({argv!r})\n"
            "new = sorted(set(sys.modules) - before)\n"
            "import json\n"
            "sys.stderr.write(json.dumps([status, new]) + '\\n')\n")
    out = subprocess.run([sys.executable, "-c", code], env=_env(), cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    status, modules = json.loads(out.stderr.strip().splitlines()[-1])
    return status, set(modules)


def _offenders(modules: set[str], names) -> list[str]:
    return sorted(m for m in modules if any(m == n or m.startswith(n + ".") for n in names))


def test_check_of_a_plain_urdf_imports_no_yaml_nor_optional_parts(tmp_path):
    model = tmp_path / "three_upu.urdf"  # its loops are inline <loop> elements: no sidecar beside the copy
    shutil.copy(ROBOTS / "three_upu.urdf", model)
    status, modules = _modules_after(["check", str(model)])
    assert status == 0
    assert "cdof.analysis" in modules and "pinocchio" in modules  # the check did run
    assert _offenders(modules, NEVER + ("yaml", "cdof.loading.safe_yaml", "json")) == []


def test_check_with_a_plain_sidecar_reads_it_without_pyyaml(tmp_path):
    status, modules = _modules_after(["check", str(ROBOTS / "three_upu.urdf")])
    assert status == 0
    assert "cdof.loading.plain_yaml" in modules  # the sidecar beside it (end-effector, expectations) was read
    assert _offenders(modules, NEVER + ("yaml", "cdof.loading.safe_yaml")) == []
    # a sidecar beyond plain key: value lines (a list) is read by PyYAML
    shutil.copy(ROBOTS / "three_upu.urdf", tmp_path / "three_upu.urdf")
    text = (ROBOTS / "three_upu.yaml").read_text().replace("end_effector: platform", "end_effector:\n  - platform")
    (tmp_path / "three_upu.yaml").write_text(text)
    status, modules = _modules_after(["check", str(tmp_path / "three_upu.urdf")])
    assert status == 0
    assert "yaml" in modules and "cdof.loading.safe_yaml" in modules
    assert _offenders(modules, NEVER) == []


def test_check_json_of_an_mjcf_model_loads_only_its_reader():
    status, modules = _modules_after(["check", str(ROBOTS / "three_upu_mjcf.xml"), "--json"])
    assert status == 0
    assert "cdof.loading.mjcf" in modules
    assert _offenders(modules, tuple(n for n in NEVER if n != "cdof.loading.mjcf")) == []


def test_version_and_help_import_no_numerics():
    for argv in (["--version"], ["--help"], ["check", "--help"]):
        status, modules = _modules_after(argv)
        assert status == 0, argv
        assert _offenders(modules, ("numpy", "pinocchio", "lxml", "yaml")) == [], argv


def _cdof(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cdof", *args], env=_env(), cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


def test_one_shot_exit_keeps_the_output_and_the_exit_status():
    """The console command ends a one-shot check with ``os._exit`` once its output is
    flushed: the whole JSON document must still arrive through a pipe, with status 0;
    a failed expectation still exits 1 with its line on stderr, bad input 2."""
    ok = _cdof("check", str(ROBOTS / "three_upu.urdf"), "--json")
    assert ok.returncode == 0, ok.stderr
    doc = json.loads(ok.stdout)
    assert doc["mobility"] == 3 and doc["actuation"]["cdof"] == 3
    failed = _cdof("check", str(ROBOTS / "three_upu.urdf"), "--expect", "mobility=2")
    assert failed.returncode == 1
    assert "expectation failed: mobility" in failed.stderr
    assert "counts:" in failed.stdout  # the text report came out before the exit
    bad = _cdof("check", str(ROBOTS / "no_such_robot.urdf"))
    assert bad.returncode == 2 and bad.stderr.startswith("cdof: error:")


def test_one_shot_exit_with_closed_standard_streams():
    """Started with stdout (or stderr) closed, as ``cdof check X >&-``: one error line
    (or none, with no stderr) and exit status 2, never a traceback."""
    for closed in ("stdout", "stderr"):
        code = ("import os, sys\n"
                f"os.close(sys.{closed}.fileno()); sys.{closed} = None\n"
                "sys.argv = ['cdof', 'check', sys.argv[1]]\n"
                "from cdof.cli import entry_point\n"
                "entry_point()\n")
        out = subprocess.run([sys.executable, "-c", code, str(ROBOTS / "three_upu.urdf")], env=_env(), cwd=ROOT,
                             capture_output=True, text=True, timeout=120)
        assert "Traceback" not in out.stderr, out.stderr
        if closed == "stdout":
            assert out.returncode == 2 and out.stderr.startswith("cdof: error: cannot write the output"), out.stderr
        else:
            assert out.returncode == 0 and "counts:" in out.stdout


def test_main_in_process_leaves_the_garbage_collector_as_it_found_it():
    from cdof import cli

    assert gc.isenabled()
    assert cli.main(["check", str(ROBOTS / "three_upu.urdf"), "--json"]) == 0
    assert gc.isenabled()
    gc.disable()
    try:
        assert cli.main(["check", str(ROBOTS / "three_upu.urdf"), "--json"]) == 0
        assert not gc.isenabled()
    finally:
        gc.enable()


@pytest.mark.parametrize("command", ["check", "scan", "view", "actuators"])
def test_parser_built_for_one_command_parses_it_as_the_full_parser(command):
    """``build_parser(command)`` adds only that command's options: its help and its
    parse of the command's own options are those of the complete parser."""
    from cdof import cli

    argv = {"check": ["check", "m.urdf", "--json", "--at", "P1=0.1", "--jobs", "2"],
            "scan": ["scan", "m.urdf", "--vary", "P1=0:1:3", "--out", "x.csv"],
            "view": ["view", "m.urdf", "--port", "8000", "--no-browser"],
            "actuators": ["actuators", "m.urdf", "--top", "3", "--json"]}[command]
    assert cli._command_in(argv) == command
    assert cli._command_in(["--strict"] + argv) == command
    full, lean = cli.build_parser(), cli.build_parser(command)
    assert vars(lean.parse_args(argv)) == vars(full.parse_args(argv))
    sub_full = next(a for a in full._actions if a.dest == "command").choices[command]
    sub_lean = next(a for a in lean._actions if a.dest == "command").choices[command]
    assert sub_lean.format_help() == sub_full.format_help()
    assert lean.format_help() == full.format_help()  # cdof --help lists every command alike
