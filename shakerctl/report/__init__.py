"""The HTML report: one self-contained file built from the analyses' result objects."""

from shakerctl.report.build import SECTION_IDS, ReportResult, build_report

__all__ = ["SECTION_IDS", "ReportResult", "build_report"]
