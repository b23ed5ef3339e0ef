"""Shared pieces of the bad-input tests: scenario and CSV mutations, and running the CLI.

Used by ``test_input_edges.py`` (explicit cases) and ``test_fuzz.py`` (hypothesis).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from typer.testing import CliRunner

from shakerctl.cli.app import app
from shakerctl.model.scenario import default_scenario_path

DEFAULT = default_scenario_path()
DEFAULT_TEXT = DEFAULT.read_text(encoding="utf-8")
MEASURED = DEFAULT.parent / "data" / "kramer1967_measured.csv"
HEADER = ("machine,freq_cpm,spring_lb_in,added_weight_lb,valve_deg,stroke_pp_in,"
          "accel_0p_in_s2")


@dataclass(frozen=True)
class Outcome:
    """One CLI run: exit status, standard output, standard error."""

    code: int
    stdout: str
    stderr: str
    exception: BaseException | None

    @property
    def error_line(self) -> str:
        """stderr with its soft wraps joined (one logical message)."""
        return re.sub(r"\s+", " ", self.stderr).strip()


def cli(*args: str) -> Outcome:
    """Run ``shakerctl ARGS`` in-process."""
    res = CliRunner().invoke(app, list(args))
    exc = res.exception if not isinstance(res.exception, SystemExit) else None
    return Outcome(res.exit_code, res.stdout, res.stderr, exc)


def assert_refused(out: Outcome, *words: str) -> str:
    """Exit 2, no traceback, nothing on stdout, one error message containing ``words``."""
    assert out.exception is None, repr(out.exception)
    assert out.code == 2, (out.code, out.stdout[-500:], out.stderr[-500:])
    assert "Traceback" not in out.stderr and out.stdout == ""
    msg = out.error_line
    assert "error" in msg.lower(), msg
    assert msg.lower().count("error:") == 1 or "Invalid value" in msg, msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


def scenario_text(section: str, key: str, value: str, text: str = DEFAULT_TEXT) -> str:
    """The default scenario with ``[section] key`` set to the TOML literal ``value``."""
    lines = text.splitlines()
    current = ""
    for n, raw in enumerate(lines):
        s = raw.strip()
        if s.startswith("["):
            current = s.strip("[]")
        elif current == section and re.match(rf"{re.escape(key)}\s*=", s):
            lines[n] = f"{key} = {value}"
            return "\n".join(lines) + "\n"
    raise KeyError(f"{section}.{key}")


def write_scenario(tmp: Path, text: str, name: str = "user.toml") -> Path:
    """Write a scenario whose [data] paths point at the packaged data files."""
    data_dir = DEFAULT.parent.resolve()
    text = re.sub(r'"(data/[^"]+)"', lambda m: f'"{(data_dir / m.group(1)).as_posix()}"', text)
    p = tmp / name
    p.write_text(text, encoding="utf-8")
    return p


def split_key(dotted: str) -> tuple[str, str]:
    """``variable.valve.closed_deg`` -> (``variable.valve``, ``closed_deg``)."""
    section, _, key = dotted.rpartition(".")
    return section, key


def csv_text(*rows: str) -> str:
    return "\n".join([HEADER, *rows]) + "\n"
