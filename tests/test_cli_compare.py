"""``shakerctl compare`` on a terminal, in a file and as CSV/JSON; the root command's speed."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("control", "numpy", "scipy", "matplotlib", "cvxpy", "numba")


def run(args: list[str], columns: int | None = None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    if columns is not None:
        env["COLUMNS"] = str(columns)
    return subprocess.run([sys.executable, "-c", "from shakerctl.cli.app import main; main()",
                           *args], capture_output=True, text=True, cwd=ROOT, env=env,
                          timeout=600, check=False)


@pytest.fixture(scope="module")
def tables() -> dict[int | None, str]:
    out = {}
    for width in (80, 100, None):  # None: piped to a file (no terminal width)
        proc = run(["compare"], width)
        assert proc.returncode == 0, proc.stderr[-2000:]
        out[width] = proc.stdout
    return out


@pytest.mark.slow
@pytest.mark.parametrize("width", [80, 100, None])
def test_tables_fit_and_keep_every_digit(tables: dict[int | None, str],
                                         width: int | None) -> None:
    text = tables[width]
    assert "\u2026" not in text
    assert max(len(line) for line in text.splitlines()) <= (width or 80)


@pytest.mark.slow
def test_blocks_are_labelled_and_residual_sign_stated(tables: dict[int | None, str]) -> None:
    text = tables[80]
    for title in ("Table 4, constant machine: stroke", "Table 4, constant machine: acceleration",
                  "Measured, constant machine: stroke", "Measured, variable machine: stroke",
                  "Table 7, variable machine: acceleration"):
        assert title in text
    assert "residual: measured - predicted" in text
    assert "residual: thesis - model" in text


@pytest.mark.slow
def test_section_prints_only_its_tables() -> None:
    proc = run(["compare", "--section", "measured"], 80)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.lstrip().startswith("Measured, constant machine")
    assert "Worst errors" not in proc.stdout and "Table 4" not in proc.stdout.split("\n")[0]


@pytest.mark.slow
def test_csv_and_json_of_every_table() -> None:
    proc = run(["compare", "--csv"])
    assert proc.returncode == 0, proc.stderr[-2000:]
    parts = [p for p in proc.stdout.split("\n\n") if p.strip()]
    names = []
    for part in parts:
        head, body = part.split("\n", 1)
        assert head.startswith("# ")
        names.append(head[2:].split(":", 1)[0])
        rows = list(csv.DictReader(io.StringIO(body)))
        assert rows, head
    js = run(["compare", "--json", "--tables"])
    assert js.returncode == 0, js.stderr[-2000:]
    doc = json.loads(js.stdout)
    assert list(doc) == names
    measured = doc["measured_constant_stroke"]["rows"]
    for r in measured:  # residual = measured - model, full precision
        if r["stroke_measured_pp_in"] is None:  # a reading the thesis did not keep
            continue
        assert r["stroke_model_residual_in"] == pytest.approx(
            r["stroke_measured_pp_in"] - r["stroke_model_pp_in"], abs=1e-12)


def test_root_command_imports_no_numerical_library() -> None:
    code = ("import sys; import shakerctl.cli.app; "
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=60, check=True)
    assert proc.stdout.strip() == ""


def test_version_and_help() -> None:
    from shakerctl import __version__

    proc = run(["--version"])
    assert proc.returncode == 0 and proc.stdout.strip() == f"shakerctl {__version__}"
    proc = run(["--help"])
    assert proc.returncode == 0 and "compare" in proc.stdout


#: text every command's help must show whole: scenario tables in brackets and CSV columns
HELP_TEXT = {
    "sweep": ("[machines.NAME]", "[fitted.MACHINE]"),
    "diagnose": ("[fitted.MACHINE]", "shakerctl[cluster]", "accel_0p_in_s2"),
    "calibrate": ("[variable.valve]", "[machines.NAME.valve]", "stroke_pp_in"),
}


@pytest.mark.parametrize("command", ["sweep", "compare", "diagnose", "schedule", "report",
                                     "calibrate", "control"])
def test_help_fits_80_columns_and_keeps_its_text(command: str) -> None:
    """Every command's help at 80 columns: no line cut short with an ellipsis, no bracketed
    scenario table swallowed as terminal markup."""
    from typer.testing import CliRunner

    from shakerctl.cli.app import app

    res = CliRunner().invoke(app, [command, "--help"], env={"COLUMNS": "80"})
    assert res.exit_code == 0, res.output
    assert all(len(line) <= 80 for line in res.output.splitlines())
    assert "\u2026" not in res.output, res.output
    assert "()" not in res.output and "( " not in res.output, res.output
    text = "".join(res.output.replace("\u2502", " ").split())
    for shown in HELP_TEXT.get(command, ()):
        assert "".join(shown.split()) in text, shown


@pytest.mark.slow
def test_progress_on_a_terminal_stderr_and_json_stdout_clean() -> None:
    """With stderr on a terminal, ``compare --json`` names each check as it runs there;
    stdout, a pipe, holds the JSON document alone."""
    import pty
    import threading

    leader, follower = pty.openpty()
    seen: list[bytes] = []

    def drain() -> None:  # read the terminal while the command runs, so it never blocks
        while True:
            try:
                chunk = os.read(leader, 65536)
            except OSError:  # the terminal is closed once the process has ended
                return
            if not chunk:
                return
            seen.append(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    proc = subprocess.Popen([sys.executable, "-c", "from shakerctl.cli.app import main; main()",
                             "compare", "--json"], stdout=subprocess.PIPE, stderr=follower,
                            cwd=ROOT, env={**env, "COLUMNS": "100", "TERM": "xterm"})
    os.close(follower)
    out, _ = proc.communicate(timeout=600)
    reader.join(timeout=10)
    os.close(leader)
    assert proc.returncode == 0
    json.loads(out)
    shown = b"".join(seen).decode("utf-8", "replace")
    for label in ("Loading the model libraries", "Tables 5-6", "Table 7"):
        assert label in shown, shown[-2000:]
