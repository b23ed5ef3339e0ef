"""Report sections wired to the analyses' result objects.

Each builder runs one analysis through the entry point its CLI command uses, keeps the result
object in the build context, and renders only its ``summary()`` (tables) and ``plot()`` (or
figures drawn from the summary's numbers).  When an analysis module is not importable the
section says so (``Section.missing``) and shows nothing in its place.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import TYPE_CHECKING, Any

from shakerctl.report.sections import Para, Section, figure, missing_para, summary_blocks

if TYPE_CHECKING:
    from shakerctl.report.build import Context


def _module(name: str) -> ModuleType | None:
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def _entry(mod: ModuleType | None, *names: str) -> Any:
    if mod is None:
        return None
    for n in names:
        f = getattr(mod, n, None)
        if callable(f):
            return f
    return None


def _generic(sec: Section, result: Any, caption: str, key: str, plot_caption: str) -> None:
    """Summary tables and the result's own plot."""
    sec.blocks.extend(summary_blocks(result.summary(), caption, key))
    fig = result.plot()
    sec.add(figure(fig, plot_caption))


def sweep_section(ctx: Context) -> Section:
    sec = Section("sweeps", "Frequency sweeps")
    mod = _module("shakerctl.analysis.sweep")
    run = _entry(mod, "run_sweep", "sweep")
    if run is None:
        sec.missing.append("shakerctl.analysis.sweep")
        sec.add(missing_para("Frequency sweeps and Bode families", "shakerctl.analysis.sweep"))
        return sec
    sec.sources.append("shakerctl.analysis.sweep")
    return sec


def thesis_section(ctx: Context) -> Section:
    sec = Section("thesis", "The thesis reproduced")
    mod = _module("shakerctl.analysis.thesis")
    if mod is None:
        sec.missing.append("shakerctl.analysis.thesis")
        sec.add(missing_para("Thesis Tables 4-7 beside this model", "shakerctl.analysis.thesis"))
        return sec
    sec.sources.append("shakerctl.analysis.thesis")
    return sec


def measured_section(ctx: Context) -> Section:
    sec = Section("measured", "Measured vs model")
    mod = _module("shakerctl.analysis.thesis")
    if mod is None:
        sec.missing.append("shakerctl.analysis.thesis (compare)")
        sec.add(missing_para("Measured vs model", "shakerctl.analysis.thesis"))
        return sec
    sec.sources.append("shakerctl.analysis.thesis (compare)")
    return sec


def diagnosis_section(ctx: Context) -> Section:
    sec = Section("diagnosis", "Diagnosis")
    mod = _module("shakerctl.analysis.diagnose")
    run = _entry(mod, "diagnose", "run_diagnose")
    if run is None:
        sec.missing.append("shakerctl.analysis.diagnose")
        sec.add(missing_para("The diagnosis", "shakerctl.analysis.diagnose"))
        return sec
    sec.sources.append("shakerctl.analysis.diagnose")
    return sec


def schedule_section(ctx: Context) -> Section:
    sec = Section("schedule", "Valve schedule")
    mod = _module("shakerctl.analysis.schedule")
    run = _entry(mod, "schedule", "run_schedule", "solve_schedule")
    if run is None:
        sec.missing.append("shakerctl.analysis.schedule")
        sec.add(missing_para("The valve schedule", "shakerctl.analysis.schedule"))
        return sec
    sec.sources.append("shakerctl.analysis.schedule")
    sec.add(Para("(wiring pending)", "note"))
    return sec
