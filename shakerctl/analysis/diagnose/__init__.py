"""Diagnosis: what the simulation gets wrong in measured data, its cause, and the gain.

``diagnose(data, scenario)`` fits the baseline (per-valve-angle damping for the variable
machine) and every effect of the catalogue that applies to each machine present, scores them
against the measurement resolution with a penalty for extra parameters, cross-validates them
leaving one frequency out, and returns one :class:`Diagnosis`.
"""

from shakerctl.analysis.diagnose.core import MARGIN, diagnose, diagnose_machine, score
from shakerctl.analysis.diagnose.result import CandidateResult, Diagnosis, MachineDiagnosis

__all__ = ["MARGIN", "CandidateResult", "Diagnosis", "MachineDiagnosis", "diagnose",
           "diagnose_machine", "score"]
