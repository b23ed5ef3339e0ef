"""Bad input at the edges: out-of-range values, huge grids, malformed CSV structure and output
faults give one message and exit status 2; legal but unusual values give a warning.

One test (or one parametrised group) per kind of input: a directory as the scenario, non-finite
and huge option values, a non-UTF-8 scenario, out-of-range CSV cells, huge grids, unwritable
outputs, non-finite and implausible scenario values, spaces inside numbers and empty option
values, an unclosed CSV quote, too little data, and too many rows.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shakerctl.analyses.measured import MAX_DATA_ROWS, parse_measured
from shakerctl.errors import InputError, InputWarning
from shakerctl.model.ranges import RANGES
from shakerctl.model.scenario import NUMERIC_KEYS, load_scenario
from shakerctl.model.units import MAX_GRID_POINTS, parse_freq, parse_grid
from tests.child import default_sigint
from tests.input_cases import (
    DEFAULT_TEXT,
    MEASURED,
    assert_refused,
    cli,
    csv_text,
    scenario_text,
    split_key,
    write_scenario,
)

RAMP = ("schedule", "--ramp", "0.3:1.4:8")
SHAKERCTL = (sys.executable, "-c", "from shakerctl.cli.entry import main; main()")  # the script


# --- a directory where a file is expected ----------------------------------------------------

@pytest.mark.parametrize("command", [["sweep"], ["compare"], ["diagnose"], ["report"],
                                     [*RAMP]])
def test_scenario_directory_is_refused(tmp_path: Path, command: list[str]) -> None:
    msg = assert_refused(cli(*command, "--scenario", str(tmp_path)), "is a directory")
    assert str(tmp_path) in msg


def test_data_directory_is_refused(tmp_path: Path) -> None:
    assert_refused(cli("diagnose", str(tmp_path)), "is a directory", str(tmp_path))
    assert_refused(cli("report", "--data", str(tmp_path), "--out", str(tmp_path / "r.html")),
                   "is a directory")


# --- schedule: non-finite and huge option values ---------------------------------------------

@pytest.mark.parametrize(("option", "value", "words"), [
    ("--freq", "inf", "finite"), ("--freq", "1e400", "finite"),
    ("--freq", "1e300", "plausible range 1 to 10000 cpm"),
    ("--weight", "inf", "finite"), ("--weight", "1e308", "plausible range"),
    ("--spring", "inf", "finite"), ("--spring", "1e300", "plausible range 0.1 to 1e+06 lb/in"),
    ("--max-rate", "inf", "finite"), ("--max-rate", "1e9", "plausible range"),
])
def test_schedule_option_out_of_range(option: str, value: str, words: str) -> None:
    t0 = time.perf_counter()
    assert_refused(cli(*RAMP, option, value, "--json"), option, words)
    assert time.perf_counter() - t0 < 5.0  # refused before any planning


def test_schedule_ramp_stroke_out_of_range() -> None:
    assert_refused(cli("schedule", "--ramp", "0.3:1e300:8"), "--ramp", "plausible range")


# --- files that are not UTF-8 ----------------------------------------------------------------

def test_scenario_not_utf8_names_the_line(tmp_path: Path) -> None:
    p = tmp_path / "latin1.toml"
    p.write_bytes(DEFAULT_TEXT.replace("name = ", "# caf\xe9\nname = ", 1).encode("latin-1"))
    line = DEFAULT_TEXT.split("name = ")[0].count("\n") + 1
    for command in (["sweep"], ["compare"], ["diagnose"]):
        assert_refused(cli(*command, "--scenario", str(p)), str(p), f"line {line}", "UTF-8")


def test_csv_not_utf8_names_the_line(tmp_path: Path) -> None:
    p = tmp_path / "latin1.csv"
    p.write_bytes(csv_text("constant,325,38,0,,1.5,900", "constant,408,38,0,,1.5,900 \xe9")
                  .encode("latin-1"))
    assert_refused(cli("diagnose", str(p)), "line 3", "UTF-8")


# --- measured CSV: cells outside their plausible range ---------------------------------------

@pytest.mark.parametrize(("row", "column"), [
    ("constant,1e300,38,0,,1.5,900", "freq_cpm"),
    ("constant,325,38,0,,1e300,900", "stroke_pp_in"),
    ("constant,325,38,0,,1.5,1e308", "accel_0p_in_s2"),
    ("variable,325,68,0,1e6,0.5,400", "valve_deg"),
    ("constant,325,1e9,0,,1.5,900", "spring_lb_in"),
    ("constant,325,38,1e9,,1.5,900", "added_weight_lb"),
])
def test_csv_cell_out_of_range(tmp_path: Path, row: str, column: str) -> None:
    p = tmp_path / "edge.csv"
    p.write_text(csv_text("constant,408,38,0,,1.5,900", row))
    msg = assert_refused(cli("diagnose", str(p), "--json"), "line 3", repr(column),
                         "plausible range")
    assert str(p) in msg


def test_csv_unusual_value_warns_once_per_column() -> None:
    text = csv_text("constant,325,38,0,,1.5,900", "constant,20,38,0,,1.5,900",
                    "constant,30,38,0,,1.5,900")
    with pytest.warns(InputWarning, match=r"'freq_cpm': 2 value\(s\).*20 at line 3"):
        parse_measured(text, "x.csv")


# --- huge grids: refused before allocation, quickly ------------------------------------------

@pytest.mark.parametrize("args", [
    ["--freq", "1:2:100000"], ["--damping", "1:2:300000"], ["--freq", "1:2:10000000000"],
    ["--freq", "100:800:5000", "--damping", "1:2:11"], ["--valve", "0:90:10000000000000000000000"],
])
def test_huge_grid_refused_fast(args: list[str]) -> None:
    t0 = time.perf_counter()
    msg = assert_refused(cli("sweep", *args, "--json"), "above the limit of",
                         f"{MAX_GRID_POINTS:,}", "--max-points")
    assert time.perf_counter() - t0 < 0.5, msg


def test_max_points_raises_the_limit() -> None:
    args = ("sweep", "--freq", "100:800:30", "--damping", "1", "--weight", "0", "--json")
    assert_refused(cli(*args, "--max-points", "29"), "30 points", "limit of 29")
    ok = cli(*args, "--max-points", "30")
    assert ok.code == 0 and len(json.loads(ok.stdout)) == 30


def test_grid_count_checked_before_parse() -> None:
    with pytest.raises(InputError, match="limit of 10 grid points"):
        parse_grid("1:2:11", "--x", max_points=10)
    assert parse_grid("1:2:10", "--x", max_points=10).size == 10


# --- output faults --------------------------------------------------------------------------

def _no_temp_left(d: Path) -> None:
    assert not [p for p in d.rglob("*") if p.name.startswith(".")], list(d.rglob("*"))


SWEEP_OUT = ("sweep", "--freq", "100:800:21", "--damping", "0.5,2")


def test_out_is_an_existing_file(tmp_path: Path) -> None:
    f = tmp_path / "taken"
    f.write_text("keep")
    assert_refused(cli(*SWEEP_OUT, "--out", str(f)), "--out", "is a file")
    assert_refused(cli(*RAMP, "--out", str(f)), "--out", "is a file")
    assert f.read_text() == "keep"


def test_out_under_a_file(tmp_path: Path) -> None:
    f = tmp_path / "taken"
    f.write_text("keep")
    assert_refused(cli(*SWEEP_OUT, "--out", str(f / "sub")), "--out", str(f))
    assert_refused(cli("report", "--out", str(f / "r.html")), "--out", str(f))


def test_report_out_is_a_directory(tmp_path: Path) -> None:
    assert_refused(cli("report", "--out", str(tmp_path)), "is a directory")


def test_out_read_only_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() == 0:  # root writes anywhere: the refusal of mkstemp stands in
        import shakerctl.io as sio

        def refuse(*args: object, **kwargs: object) -> tuple[int, str]:
            raise PermissionError(errno.EACCES, "Permission denied")

        monkeypatch.setattr(sio.tempfile, "mkstemp", refuse)
    else:
        d.chmod(0o500)
    try:
        for command in (SWEEP_OUT, RAMP):
            assert_refused(cli(*command, "--out", str(d)), "--out", "Permission denied")
        assert_refused(cli("report", "--out", str(d / "r.html")), "Permission denied")
    finally:
        d.chmod(0o700)
    assert list(d.iterdir()) == []


def test_full_disk_writes_none_of_the_set(tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """The CSV is written, the first plot meets a full disk: no file of the set appears."""
    import shakerctl.io as sio

    real = os.fdopen
    calls = {"n": 0}

    class Full:
        def __init__(self, fh: object) -> None:
            self.fh = fh

        def __enter__(self) -> Full:
            return self

        def __exit__(self, *exc: object) -> None:
            self.fh.close()  # type: ignore[attr-defined]

        def write(self, data: bytes) -> int:
            raise OSError(errno.ENOSPC, "No space left on device")

    def fdopen(fd: int, *args: object, **kwargs: object) -> object:
        calls["n"] += 1
        fh = real(fd, *args, **kwargs)  # type: ignore[call-overload]
        return fh if calls["n"] == 1 else Full(fh)

    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep_variable.csv").write_text("old")
    monkeypatch.setattr(sio.os, "fdopen", fdopen)
    msg = assert_refused(cli(*SWEEP_OUT, "--out", str(out)), "No space left on device",
                         "nothing was written")
    assert str(out / "bode_variable_damping_K68_W0.svg") in msg  # the final name, not a temp
    assert sorted(p.name for p in out.iterdir()) == ["sweep_variable.csv"]
    assert (out / "sweep_variable.csv").read_text() == "old"
    _no_temp_left(out)


@pytest.mark.slow
def test_compare_out_is_one_set(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """compare --out writes its figure, CSV and JSON as a set: all three, or on a full disk
    none of them; a file in the way of the directory is refused before any work."""
    import shakerctl.analyses.sweep as sweep_mod
    import shakerctl.cli.compare as compare_mod

    out = tmp_path / "cmp"
    res = cli("compare", "--out", str(out), "--section", "headline")
    assert res.code == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "measured_comparison.csv", "thesis_comparison.json", "thesis_comparison.svg"]
    blocked = tmp_path / "file"
    blocked.write_text("x")
    assert_refused(cli("compare", "--out", str(blocked)), str(blocked))
    real = compare_mod.write_atomic
    calls = {"n": 0}

    def full(path: Path, data: str | bytes) -> Path:
        calls["n"] += 1  # the figure is written first, then the CSV meets a full disk
        if calls["n"] == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(compare_mod, "write_atomic", full)
    monkeypatch.setattr(sweep_mod, "write_atomic", full)
    fresh = tmp_path / "cmp2"
    assert_refused(cli("compare", "--out", str(fresh), "--section", "headline"),
                   "No space left on device")
    assert list(fresh.iterdir()) == []


def _limit_file_size() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (30_000, 30_000))


@pytest.mark.slow
def test_file_size_limit_real_process(tmp_path: Path) -> None:
    """A real process whose files may not exceed 30 kB: the CSV fits, the plots do not."""
    out = tmp_path / "out"
    r = subprocess.run([*SHAKERCTL, *SWEEP_OUT, "--out", str(out)],
                       capture_output=True, text=True, preexec_fn=_limit_file_size, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
    if r.returncode == 0:
        pytest.skip("the file-size limit is not enforced here")
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "File too large" in r.stderr
    assert list(out.iterdir()) == []


@pytest.mark.slow
def test_interrupt_leaves_the_old_set(tmp_path: Path) -> None:
    """Ctrl-C while a set is computed: exit 130, the old files intact, no temporary files."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep_variable.csv").write_text("old")
    # 200,000 points: about 5 s on an idle machine, 1 s of it start-up
    p = subprocess.Popen([*SHAKERCTL, "sweep", "--freq", "100:800:50000", "--damping", "1,2",
                          "--max-points", "200000", "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])},
                         preexec_fn=default_sigint)
    time.sleep(2.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("the sweep finished before the interrupt")
    assert p.returncode == 130, err
    assert sorted(q.name for q in out.iterdir()) == ["sweep_variable.csv"]
    assert (out / "sweep_variable.csv").read_text() == "old"


# --- scenario values: non-finite, huge, tiny, inconsistent -----------------------------------

@pytest.mark.parametrize("dotted", sorted(NUMERIC_KEYS))
@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e300"])
def test_every_numeric_key_refuses_nonfinite_and_huge(tmp_path: Path, dotted: str,
                                                      value: str) -> None:
    section, key = split_key(dotted)
    literal = f"[{value}]" if _is_list(key) else value
    text = scenario_text(section, key, literal)
    p = write_scenario(tmp_path, text)
    with pytest.raises(InputError) as exc:
        load_scenario(p)
    assert exc.value.key == dotted and str(p) in str(exc.value)
    assert "finite" in str(exc.value) or "plausible range" in str(exc.value)


def _is_list(key: str) -> bool:
    return key in ("spring_lb_in", "added_weight_lb", "freq_cpm", "valve_deg")


@pytest.mark.parametrize(("section", "key", "value", "words"), [
    ("variable.valve", "closed_deg", "360", "plausible range 1 to 180 deg"),
    ("variable.valve", "closed_deg", "1e-30", "plausible range"),
    ("variable.valve", "max_deg", "10", "outside its travel"),
    ("constant", "housing_mass_lb_s2_in", "1e30", "plausible range 0.001 to 100 lb-s^2/in"),
    ("variable", "rod_mass_lb_s2_in", "1e-30", "plausible range"),
    ("constant", "beam_damping_ratio", "1e30", "plausible range 0 to 1"),
    ("variable", "valve_deg", "[0, 95]", "outside the valve's travel"),
    ("variable.valve", "leak_area_frac", "1e-6", "closed-valve damping"),
    ("constant", "freq_cpm", "[325, 1e6]", "plausible range 1 to 10000 cpm"),
    ("constant", "crank_throw_in", "10000000000000000000000", "plausible range"),
    ("variable", "rod_mass_lb_s2_in", "350", "if 350 is the part's weight in lb, its mass is "
     "350 / 386.1 in/s^2 = 0.9065 lb-s^2/in"),
    ("variable.valve", "closed_deg", "120", "closed_deg = 120 deg, outside its travel 0 to "
     "max_deg = 90 deg"),
])
def test_implausible_scenario_value(tmp_path: Path, section: str, key: str, value: str,
                                    words: str) -> None:
    p = write_scenario(tmp_path, scenario_text(section, key, value))
    msg = assert_refused(cli("sweep", "--scenario", str(p), "--json"), str(p), words)
    assert "line " in msg  # the line of the key in the file
    assert "warning" not in msg  # one message: no warning about a value of a refused file


def test_mass_that_looks_like_a_weight_warns_with_its_mass(tmp_path: Path) -> None:
    p = write_scenario(tmp_path, scenario_text("variable", "rod_mass_lb_s2_in", "50"))
    out = cli("sweep", "--scenario", str(p), "--freq", "325", "--damping", "1", "--json")
    assert out.code == 0, out.stderr
    assert out.error_line == (
        f"shakerctl: warning: {p}, line 29, key 'variable.rod_mass_lb_s2_in': 50 lb-s^2/in is "
        "unusual (typical 0.01 to 10 lb-s^2/in); if 50 is the part's weight in lb, its mass "
        "is 50 / 386.1 in/s^2 = 0.1295 lb-s^2/in; using it")


def test_unusual_scenario_value_warns_and_runs(tmp_path: Path) -> None:
    p = write_scenario(tmp_path, scenario_text("variable", "beam_damping_ratio", "0.5"))
    out = cli("sweep", "--scenario", str(p), "--freq", "325", "--damping", "1", "--weight", "0",
              "--json")
    assert out.code == 0, out.stderr
    assert "shakerctl: warning:" in out.stderr and "0.5" in out.stderr
    assert "typical 0 to 0.2" in out.error_line
    assert json.loads(out.stdout)[0]["stroke_pp_in"] > 0


def test_unusual_option_value_warns_with_the_number() -> None:
    out = cli("sweep", "--freq", "5000", "--damping", "1", "--weight", "0", "--json")
    assert out.code == 0
    assert out.error_line == ("shakerctl: warning: --freq: 5000 cpm is unusual (typical 60 to "
                              "3000 cpm); using it")


# --- extreme option values of a sweep -------------------------------------------------------

@pytest.mark.parametrize(("args", "option"), [
    (["--freq", "1e308"], "--freq"), (["--weight", "1e308"], "--weight"),
    (["--damping", "1e308"], "--damping"), (["--spring", "1e-308"], "--spring"),
    (["--machine", "constant", "--freq", "1e308"], "--freq"), (["--valve", "-1"], "--valve"),
])
def test_sweep_extreme_values_refused(args: list[str], option: str) -> None:
    assert_refused(cli("sweep", *args, "--json"), option, "plausible range")


@pytest.mark.parametrize("machine", ["constant", "variable"])
def test_sweep_at_the_range_ends_is_finite_or_flagged(machine: str) -> None:
    extra = ["--damping", "0,100000"] if machine == "variable" else []
    out = cli("sweep", "--machine", machine, "--freq", "1,10000", "--spring", "0.1,1000000",
              "--weight", "0,10000", *extra, "--json")
    assert out.code == 0, out.stderr
    for rec in json.loads(out.stdout):
        if rec.get("resonance"):
            assert rec["stroke_pp_in"] is None
        else:
            assert all(isinstance(rec[k], float) for k in ("stroke_pp_in", "accel_0p_in_s2",
                                                           "phase_deg")), rec
    assert "RuntimeWarning" not in out.stderr


# --- grid strings: spaces inside numbers, empty values ---------------------------------------

@pytest.mark.parametrize(("args", "words"), [
    (["--freq", "325 408"], "a space inside the number"),
    (["--freq", "3 25,408"], "a space inside the number"),
    (["--damping", ""], "--damping: empty value"),
    (["--freq", ""], "--freq: empty value"), (["--spring", " "], "--spring: empty value"),
    (["--valve", ""], "--valve: empty value"), (["--fig-format", ""], "--fig-format"),
    (["--freq", "325,,408"], "empty value in"), (["--freq", "inf"], "cannot read 'inf'"),
    (["--freq", "1_000"], "cannot read"), (["--freq", "100:800:7.5"], "whole number"),
])
def test_grid_string_refused(args: list[str], words: str) -> None:
    assert_refused(cli("sweep", *args, "--json"), words)


@pytest.mark.parametrize("command", [["sweep", "--out"], ["sweep", "--scenario"],
                                     [*RAMP, "--out"], ["report", "--out"],
                                     ["report", "--data"]])
def test_empty_path_option_refused(command: list[str]) -> None:
    assert_refused(cli(*command, ""), "empty value")


def test_spaces_around_values_and_before_the_unit_are_fine() -> None:
    assert parse_freq(" 5 : 10 : 6 hz ").tolist() == pytest.approx([300, 360, 420, 480, 540, 600])
    assert parse_grid(" 0.5 , 2 ", "--damping").tolist() == [0.5, 2.0]


# --- CSV structure --------------------------------------------------------------------------

def test_unclosed_quote_is_refused_with_its_line(tmp_path: Path) -> None:
    lines = MEASURED.read_text().splitlines()
    lines[1] = lines[1].replace("constant,325", 'constant,"325', 1)
    p = tmp_path / "quote.csv"
    p.write_text("\n".join(lines) + "\n")
    msg = assert_refused(cli("diagnose", str(p), "--json"), "line 2", "quote")
    assert f"line {len(lines)}" in msg  # where the swallowed rows end


def test_quoted_field_across_lines_is_refused() -> None:
    with pytest.raises(InputError, match="line 3.*runs from line 3 on to line 4"):
        parse_measured(csv_text("constant,325,38,0,,1.5,900",
                                'constant,408,38,0,,"1.5\n",900'), "x.csv")


def test_nul_byte_is_refused_with_its_line() -> None:
    with pytest.raises(InputError, match="line 3"):
        parse_measured(csv_text("constant,325,38,0,,1.5,900", "constant,408\x00,38,0,,1.5,900"),
                       "x.csv")


def test_every_machine_of_the_thesis_file_is_read() -> None:
    from shakerctl.analyses.measured import load_measured

    md = load_measured(MEASURED)
    n_lines = len([ln for ln in MEASURED.read_text().splitlines() if ln.strip()]) - 1
    assert sum(len(d) for d in md.machines.values()) == n_lines
    assert set(md.machines) == {"constant", "variable"}


# --- too little data ------------------------------------------------------------------------

def test_one_row_csv_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "one.csv"
    p.write_text(csv_text("constant,325,38,0,,1.5,900"))
    assert_refused(cli("diagnose", str(p), "--json"), "constant machine",
                   "1 frequency", "line 2")


def test_single_frequency_per_machine_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "onefreq.csv"
    p.write_text(csv_text("constant,325,38,0,,1.5,900", "constant,408,38,0,,1.5,900",
                          "variable,325,68,0,20,0.5,400", "variable,325,68,0,60,0.9,500"))
    assert_refused(cli("diagnose", str(p), "--json"), "variable machine", "1 frequency")


def test_too_few_readings_for_the_smallest_candidate(tmp_path: Path) -> None:
    # two angles: every variable-machine candidate fits a damping per angle (2 parameters at
    # least), and 2 readings are one too few
    p = tmp_path / "few.csv"
    p.write_text(csv_text("variable,325,68,0,20,0.5,", "variable,408,68,0,60,0.9,"))
    assert_refused(cli("diagnose", str(p), "--json"), "variable machine", "2 readings",
                   "at least 3")


# --- too many rows --------------------------------------------------------------------------

def test_ten_thousand_rows_refused_fast(tmp_path: Path) -> None:
    rows = [f"constant,{300 + i % 300},38,0,,1.5,900" for i in range(10_000)]
    p = tmp_path / "big.csv"
    p.write_text(csv_text(*rows))
    t0 = time.perf_counter()
    assert_refused(cli("diagnose", str(p), "--json"), "10000 data rows",
                   f"limit of {MAX_DATA_ROWS}", "--max-rows")
    assert time.perf_counter() - t0 < 5.0


def test_range_table_is_consistent() -> None:
    for name, r in RANGES.items():
        assert r.lo <= r.typical_lo <= r.typical_hi <= r.hi, name
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)  # the default lies in every typical range
        sc = load_scenario()
    assert sc.variable.valve.closed_deg <= sc.variable.valve.max_deg


def test_ranges_and_limits_are_documented() -> None:
    from shakerctl.model.ranges import MAX_LIST_LENGTH
    from shakerctl.model.scenario import MAX_SCENARIO_BYTES

    doc = (Path(__file__).parents[1] / "docs" / "scenario-format.md").read_text()
    for name, r in RANGES.items():
        row = (f"| `{name}` | {r.unit or '-'} | {r.lo:g} to {r.hi:g} | "
               f"{r.typical_lo:g} to {r.typical_hi:g} | {r.why} |")
        assert row in doc, row
    for limit in (MAX_GRID_POINTS, MAX_DATA_ROWS, MAX_LIST_LENGTH, MAX_SCENARIO_BYTES):
        assert f"{limit:,}" in doc, limit


def test_sweep_json_reruns_are_byte_identical() -> None:
    args = ("sweep", "--freq", "100:800:41", "--valve", "0,45,90", "--json")
    first, second = cli(*args), cli(*args)
    assert first.code == 0 and first.stdout == second.stdout


def test_output_set_puts_back_the_old_files_when_a_rename_fails(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shakerctl.io as sio

    (tmp_path / "a.txt").write_text("old a")
    (tmp_path / "b.txt").write_text("old b")
    real = os.replace
    calls = {"n": 0}

    def replace(src: str | Path, dst: str | Path) -> None:
        if Path(dst).parent == tmp_path and not Path(src).name.startswith(".old"):
            calls["n"] += 1  # the renames that move the set into place
            if calls["n"] == 2:
                raise OSError(errno.EIO, "Input/output error")
        real(src, dst)

    monkeypatch.setattr(sio.os, "replace", replace)
    with pytest.raises(InputError, match="b.txt: cannot write: Input/output error"):
        sio.write_set(tmp_path, {"a.txt": "new a", "b.txt": "new b"})
    assert calls["n"] == 2  # a.txt was moved into place, b.txt failed
    assert (tmp_path / "a.txt").read_text() == "old a"
    assert (tmp_path / "b.txt").read_text() == "old b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
