"""Fuzzed input: grid strings, scenario values and measured CSV files.

Every case ends in one of two ways: exit status 0 with finite values (or values flagged
``resonance``), or exit status 2 with one error message and no traceback; never another
exception, and within a bounded time and memory.  The examples are derandomised, so a run
gives the same cases on every machine.
"""

from __future__ import annotations

import csv
import io
import json
import math
import resource
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from shakerctl.analyses.measured import parse_measured
from shakerctl.errors import InputError
from shakerctl.model.ranges import RANGES
from shakerctl.model.scenario import NUMERIC_KEYS, load_scenario
from shakerctl.model.units import parse_freq, parse_grid
from tests.input_cases import (
    MEASURED,
    Outcome,
    assert_refused,
    cli,
    scenario_text,
    split_key,
    write_scenario,
)

MAX_POINTS = 2_000  #: the CLI cases' grid limit (keeps each accepted case well under a second)
# slow: every case runs the command line on hundreds of generated inputs
pytestmark = [pytest.mark.filterwarnings("ignore::shakerctl.errors.InputWarning"),
              pytest.mark.slow]


def fuzz(n: int, deadline_ms: int | None = 2_000) -> Callable[[Any], Any]:
    """Derandomised hypothesis settings with ``n`` examples."""
    return settings(max_examples=n, deadline=deadline_ms, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.filter_too_much])


def assert_finite_or_flagged(out: Outcome) -> None:
    """Exit 0 and every record finite, or flagged ``resonance`` with null values."""
    assert out.exception is None, repr(out.exception)
    assert out.code == 0, out.stderr
    assert "Traceback" not in out.stderr and "RuntimeWarning" not in out.stderr
    for rec in json.loads(out.stdout):
        if rec.get("resonance"):
            assert rec["stroke_pp_in"] is None and rec["accel_0p_in_s2"] is None
            continue
        for k in ("stroke_pp_in", "accel_0p_in_s2", "phase_deg"):
            assert isinstance(rec[k], float) and math.isfinite(rec[k]), rec


def assert_ok_or_refused(out: Outcome) -> None:
    if out.code == 0:
        assert_finite_or_flagged(out)
    else:
        assert_refused(out)


@pytest.fixture(scope="module", autouse=True)
def bounded_memory() -> Any:
    """The whole module adds at most a few hundred MB to the process's peak (measured after
    the libraries are imported by one small sweep, so that the deadlines time the cases)."""
    assert cli("sweep", "--freq", "325", "--damping", "1", "--weight", "0", "--json").code == 0
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    yield
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 400, f"peak RSS grew by {grown_mb:.0f} MB"


# --- grid strings ----------------------------------------------------------------------------

_PIECES = ["0", "1", "2", "5", "9", "12", "325", "408", "800", ".", ".5", "1.", "e", "e3", "E-2",
           "e400", "-", "+", ",", ",", ":", ":", " ", "\t", "inf", "nan", "_", "1e308",
           "10000000000", "hz", "rad/s", "cpm", "x", "\u0663", "0x10", "1e-308", ""]
grid_text = st.lists(st.sampled_from(_PIECES), max_size=9).map("".join)
range_text = st.builds(lambda a, b, n: f"{a}:{b}:{n}",
                       st.sampled_from(["0", "1", "-5", "100", "1e5", "1e300", " 3", "3 0"]),
                       st.sampled_from(["2", "800", "1e4", "inf", "", "4 5"]),
                       st.sampled_from(["1", "2", "0", "3.5", "2000", "2001", "99999999999",
                                        "-3", " 4 ", "1 0"]))


@fuzz(1000, deadline_ms=500)
@given(text=st.one_of(grid_text, range_text, st.text(max_size=12)))
def test_grid_parse_is_bounded(text: str) -> None:
    """Library level: an array of at most the limit, finite and in range, or an InputError."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        for parse in (lambda: parse_freq(text, max_points=MAX_POINTS),
                      lambda: parse_grid(text, "--damping", rng=RANGES["damping_lb_s_in"],
                                         max_points=MAX_POINTS)):
            try:
                a = parse()
            except InputError as exc:
                assert str(exc).startswith(("--freq", "--damping")), str(exc)
                continue
            assert 1 <= a.size <= MAX_POINTS and np.all(np.isfinite(a))
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak < 5e6 and time.perf_counter() - t0 < 0.5


OPTIONS = ["--freq", "--spring", "--weight", "--damping", "--valve"]


@fuzz(200)
@given(option=st.sampled_from(OPTIONS), text=st.one_of(grid_text, range_text),
       machine=st.sampled_from(["variable", "constant"]))
def test_grid_option_cli(option: str, text: str, machine: str) -> None:
    """A fuzzed grid option of ``sweep``: finite, flagged output, or exit 2 with one message."""
    args = ["sweep", "--machine", machine, "--json", "--max-points", str(MAX_POINTS)]
    if option != "--freq":
        args += ["--freq", "325,408"]
    if machine == "constant" and option in ("--damping", "--valve"):
        out = cli(*args, option, text)
        assert_refused(out)
        return
    assert_ok_or_refused(cli(*args, option, text))


# --- scenario values -------------------------------------------------------------------------

def _values(rng_name: str) -> st.SearchStrategy[str]:
    r = RANGES[rng_name]
    specials = ["inf", "-inf", "nan", "1e300", "1e-300", "-1", "0", "-0.0", "1e308",
                "100000000000000000000000", '"3"', "true", "[]", "[1, 2]", "{a = 1}"]
    edges = [r.lo, r.hi, r.typical_lo, r.typical_hi, r.lo / 10, r.hi * 10, r.hi * 1.000001,
             (r.typical_lo + r.typical_hi) / 2]
    return st.one_of(st.sampled_from(specials), st.sampled_from([repr(float(e)) for e in edges]),
                     st.floats(allow_nan=False, allow_infinity=False).map(repr))


@st.composite
def scenario_mutation(draw: st.DrawFn) -> tuple[str, str]:
    dotted = draw(st.sampled_from(sorted(NUMERIC_KEYS)))
    value = draw(_values(NUMERIC_KEYS[dotted]))
    key = dotted.rsplit(".", 1)[1]
    if key in ("spring_lb_in", "added_weight_lb", "freq_cpm", "valve_deg"):
        value = draw(st.sampled_from([f"[{value}]", f"[1, {value}]", value]))
    return dotted, value


@fuzz(600, deadline_ms=1_000)
@given(mutation=scenario_mutation())
def test_scenario_mutation_loads_or_names_the_key(mutation: tuple[str, str]) -> None:
    """Library level: a valid scenario whose values lie in range, or an InputError naming the
    key (or the TOML fault)."""
    dotted, value = mutation
    section, key = split_key(dotted)
    with tempfile.TemporaryDirectory() as tmp:
        p = write_scenario(Path(tmp), scenario_text(section, key, value))
        try:
            sc = load_scenario(p)
        except InputError as exc:
            msg = str(exc)
            assert str(p) in msg
            assert exc.key is not None or "TOML" in msg, msg
            return
    for name in ("constant", "variable"):
        m = sc.machine(name)
        assert RANGES["crank_throw_in"].lo <= m.crank_throw_in <= RANGES["crank_throw_in"].hi
    assert sc.variable.valve.closed_deg <= sc.variable.valve.max_deg


@fuzz(150, deadline_ms=5_000)
@given(mutation=scenario_mutation(), machine=st.sampled_from(["variable", "constant"]))
def test_scenario_mutation_cli_sweep(mutation: tuple[str, str], machine: str) -> None:
    """A mutated scenario through ``sweep``: finite, flagged output, or exit 2."""
    dotted, value = mutation
    section, key = split_key(dotted)
    with tempfile.TemporaryDirectory() as tmp:
        p = write_scenario(Path(tmp), scenario_text(section, key, value))
        extra = ["--valve", "0,45,90"] if machine == "variable" else []
        out = cli("sweep", "--machine", machine, "--scenario", str(p), "--freq", "100:800:15",
                  *extra, "--json")
    assert_ok_or_refused(out)
    if out.code == 2:
        assert str(p) in out.error_line


# --- measured CSV files ----------------------------------------------------------------------

BASE_CSV = MEASURED.read_text()
BASE_LINES = BASE_CSV.splitlines()
_CELLS = ["", " ", "1e300", "-1", "nan", "inf", "0", "1e-300", '"', '""', '"3"', "a,b", "\x00",
          "\r", "\n", "325", "variable", "constant", "1e6", "12", "\ufeff", "\u2028", "  7  "]


@st.composite
def csv_mutation(draw: st.DrawFn) -> str:
    lines = list(BASE_LINES)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["cell", "insert", "delete", "truncate", "quote", "dup",
                                     "header"]))
        n = draw(st.integers(0, len(lines) - 1)) if lines else 0
        if not lines:
            break
        if kind == "cell":
            cells = lines[n].split(",")
            i = draw(st.integers(0, len(cells) - 1))
            cells[i] = draw(st.one_of(st.sampled_from(_CELLS), st.text(max_size=6)))
            lines[n] = ",".join(cells)
        elif kind == "insert":
            lines.insert(n, draw(st.one_of(st.sampled_from(_CELLS), st.text(max_size=20))))
        elif kind == "delete":
            del lines[n]
        elif kind == "truncate":
            lines = lines[: n + 1]
            lines[-1] = lines[-1][: draw(st.integers(0, len(lines[-1])))]
        elif kind == "quote":
            pos = draw(st.integers(0, len(lines[n])))
            lines[n] = lines[n][:pos] + '"' + lines[n][pos:]
        elif kind == "dup":
            lines[n:n] = [lines[n]] * draw(st.integers(1, 5))
        else:
            lines[0] = lines[0].replace(draw(st.sampled_from(["freq_cpm", "machine", ","])),
                                        draw(st.sampled_from(["", "x", ",,", "machine"])), 1)
    return "\n".join(lines) + draw(st.sampled_from(["\n", "", "\r\n", "\n\n"]))


@fuzz(1000, deadline_ms=1_000)
@given(text=csv_mutation())
def test_csv_mutation_parses_or_names_the_line(text: str) -> None:
    """Library level: every row of the file read (no machine lost), or an InputError with the
    line."""
    try:
        md = parse_measured(text, "fuzz.csv")
    except InputError as exc:
        assert str(exc).startswith("fuzz.csv, line "), str(exc)
        return
    # no row vanished: every non-blank line after the header is a row of some machine
    records = list(csv.reader(io.StringIO(text, newline="")))
    non_blank = [r for r in records[1:] if any(c.strip() for c in r)]
    assert sum(len(d) for d in md.machines.values()) == len(non_blank)
    for d in md.machines.values():
        for a in (d.freq_cpm, d.spring_lb_in, d.added_weight_lb):
            assert np.all(np.isfinite(a))
        for a in (d.stroke_pp_in, d.accel_0p_in_s2):
            assert not np.any(np.isinf(a))


@fuzz(150, deadline_ms=2_000)
@given(text=csv_mutation())
def test_csv_mutation_cli_refusal(text: str) -> None:
    """A mutated file that the loader refuses: ``diagnose`` exits 2 with the loader's message
    (the line), before any fitting.  (A diagnosis of an accepted file takes 15 s or more, so
    the accepted side is the library test above and the explicit cases of
    ``test_input_edges.py``.)"""
    try:
        parse_measured(text, "fuzz.csv")
    except InputError as exc:
        expected = str(exc).split(": ", 1)[1]
    else:
        assume(False)
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "fuzz.csv"
        p.write_bytes(text.encode("utf-8", "surrogatepass"))
        out = cli("diagnose", str(p), "--json")
    msg = assert_refused(out, str(p), "line ")
    assert expected.split(",")[0][:40] in msg or "UTF-8" in msg, (expected, msg)


# --- schedule options ------------------------------------------------------------------------

@pytest.mark.slow
@fuzz(16, deadline_ms=None)
@given(option=st.sampled_from(["--freq", "--weight", "--spring", "--max-rate", "--hold"]),
       value=st.sampled_from(["inf", "1e300", "-1", "0", "1e-300", "1", "10000", "3000",
                              "9999", "0.01"]))
def test_schedule_option(option: str, value: str) -> None:
    """A fuzzed schedule option: a finite schedule, or exit 2 with one message."""
    t0 = time.perf_counter()
    out = cli("schedule", "--ramp", "0.3:1.2:2", option, value, "--json")
    assert time.perf_counter() - t0 < 60
    if out.code == 2:
        assert_refused(out, option.split("-")[-1] if option != "--hold" else "")
        return
    assert out.code == 0 and out.exception is None, (out.stderr, out.exception)
    doc = json.loads(out.stdout)
    for k in ("rms_error_in", "max_error_in", "max_rate_deg_s"):
        assert isinstance(doc[k], float) and math.isfinite(doc[k]), (k, doc[k])
    for sample in doc["samples"]:
        assert all(v is not None for v in sample.values()), sample
