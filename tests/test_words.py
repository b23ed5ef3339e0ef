"""The repository describes the product, not how it was made.

Every text file that git tracks (README, docs, code, comments, docstrings, tests, scenarios,
the committed report) is searched for the phrases of :data:`PHRASES`: references to numbered
work items and to the sittings the work was done in, and wording that tells a history instead
of a state (a former value in parentheses, a comparison with an earlier version of the code).
Each phrase is a case-insensitive regular expression with word boundaries, chosen so that
ordinary technical wording does not match: "is used to compute" and "the previous table" are
fine, "it used to take" is not.

Binary files are skipped, and so are the base64 images of ``reports/*.html``.  This file is
skipped too: it has to spell the phrases out.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SELF = Path(__file__).resolve().relative_to(ROOT).as_posix()

#: (regular expression, what it stands for); matched case-insensitively, line by line
PHRASES: tuple[tuple[str, str], ...] = (
    (r"\bissues? #?\d", "a numbered work item"),
    (r"\bthe (?:\w+ )?issue\b", "a work item ('the issue', 'the diagnosis issue')"),
    (r"\bissue's\b", "a work item's text"),
    (r"(?<!scope=\")\bsessions?\b", "a working sitting"),  # not pytest's fixture scope
    (r"\bpreviously\b", "history"),
    (r"\bformerly\b", "history"),
    (r"\bused to be\b", "history"),
    (r"\b(?:it|they|we|which|cases|seeds?(?: \d+)?) used to\b", "history ('it used to take')"),
    (r"\bthe (?:previous|old|new) (?:code|version|build|implementation|solver)\b",
     "a comparison with another version of the code"),
    (r"\bthis (?:build|commit|branch)\b", "a particular build"),
    (r"\bside runs?\b", "a run outside the product"),
    (r"\(was\s+[-\d.]", "a former value ('(was 0.3)')"),
    (r"\bbefore:", "a former value ('before: 8 %')"),
)
PATTERNS = [(re.compile(p, re.IGNORECASE), p, what) for p, what in PHRASES]

#: base64 payloads (inline images) are data, not text
BASE64 = re.compile(r"base64,[A-Za-z0-9+/=\s]{16,}")


def tracked_text_files() -> list[Path]:
    """The files git tracks, minus binary ones (a NUL byte or not UTF-8) and this file."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    files = []
    for name in out.stdout.decode("utf-8").split("\0"):
        if not name or name == SELF:
            continue
        path = ROOT / name
        if not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue
        try:
            data.decode("utf-8")
        except UnicodeDecodeError:
            continue
        files.append(path)
    return files


def offending_lines(path: Path) -> list[str]:
    """``file:line: [phrase] text`` for every line of ``path`` that holds a phrase."""
    text = path.read_text(encoding="utf-8")
    rel = path.relative_to(ROOT).as_posix()
    if rel.startswith("reports/") and rel.endswith(".html"):
        text = BASE64.sub("base64,", text)
    hits = []
    for n, line in enumerate(text.splitlines(), start=1):
        for rx, pattern, what in PATTERNS:
            if rx.search(line):
                hits.append(f"{rel}:{n}: [{what}: {pattern}] {line.strip()[:160]}")
    return hits


@pytest.mark.parametrize(("pattern", "sample"), [
    (r"\bissues? #?\d", "the keys of issue 4"),
    (r"\bthe (?:\w+ )?issue\b", "names fixed by the diagnosis issue"),
    (r"\bthe (?:\w+ )?issue\b", "within the issue's ranges"),
    (r"(?<!scope=\")\bsessions?\b", "this session's machine"),
    (r"\b(?:it|they|we|which|cases|seeds?(?: \d+)?) used to\b", "the clearance cases used to sit"),
    (r"\bthe (?:previous|old|new) (?:code|version|build|implementation|solver)\b",
     "The previous code took 23.6 s"),
    (r"\bside runs?\b", "A side run that refines them"),
    (r"\(was\s+[-\d.]", "stiffness 800 lb/in (was 4000)"),
    (r"\bbefore:", "within 0.5 %; before: -8 %"),
])
def test_phrases_catch_history(pattern: str, sample: str) -> None:
    assert re.search(pattern, sample, re.IGNORECASE)


@pytest.mark.parametrize("sample", [
    "the least squares used to compute the fit",
    "a spring is used to model the limb",
    "each box +-1 node of the previous table",
    "the damping no longer changes past closure",
    "the readings were taken at 0.25 g resolution",
    "refused before any work",
    "issue a warning with the value",
    '@pytest.fixture(scope="session")',
])
def test_phrases_leave_technical_wording_alone(sample: str) -> None:
    assert not [p for rx, p, _ in PATTERNS if rx.search(sample)]


def test_no_development_process_words() -> None:
    files = tracked_text_files()
    assert any(f.name == "README.md" for f in files)
    hits = [h for f in files for h in offending_lines(f)]
    assert not hits, ("development-process wording (describe the product, not its history):\n"
                      + "\n".join(hits))
