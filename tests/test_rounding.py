"""Fitted values rounded to their standard errors (:func:`shakerctl.analyses.diagnose.estimates.
rounded`), as the diagnosis's text and the report print them."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from shakerctl.analyses.diagnose.estimates import rounded


@pytest.mark.parametrize(("value", "stderr", "text"), [
    (58.71, 7.486, "58.7 +/- 7.5"),
    (2.8391, 0.1002, "2.84 +/- 0.10"),
    (0.94008, 0.00137, "0.9401 +/- 0.0014"),
    (27077.0, 1234.0, "27100 +/- 1200"),
    (62.48, 101.3, "not determined (60 +/- 100)"),
    (-0.5, 0.5, "not determined (-0.50 +/- 0.50)"),
    (3e5, None, "3e+05 (stderr n/a)"),
])
def test_examples(value: float, stderr: float | None, text: str) -> None:
    assert rounded(value, stderr) == text


@given(value=st.floats(-1e6, 1e6, allow_nan=False).filter(lambda v: abs(v) > 1e-6),
       stderr=st.floats(1e-6, 1e6))
def test_two_digits_of_error_and_the_value_to_its_place(value: float, stderr: float) -> None:
    """The error keeps two significant digits, the value is within half a unit of that last
    digit, and a value no larger than its error is not determined."""
    text = rounded(value, stderr)
    if stderr >= abs(value):
        assert text.startswith("not determined (") and text.endswith(")")
        text = text[len("not determined ("):-1]
    v_text, e_text = text.split(" +/- ")
    place = 10.0 ** (math.floor(math.log10(stderr)) - 1)
    assert abs(float(v_text) - value) <= 0.5 * place * (1 + 1e-9)
    assert abs(float(e_text) - stderr) <= 0.5 * place * (1 + 1e-9)
