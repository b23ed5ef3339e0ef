"""Diagnosis: what the simulation gets wrong in measured data, its cause, and the gain.

``diagnose(data, scenario=None, *, beam_damping_ratio=None, effects=None, cv=True)`` fits, for
each machine present in ``data``,

* the baseline: the shared linear model with structural beam damping (a few percent) and, for
  the variable machine, one viscous damping coefficient per valve angle (shared by every
  frequency and added weight at that angle);
* every effect of the catalogue that applies to the machine (:mod:`.candidates`): its global
  parameters within their ranges of interest plus the per-angle damping;
* the acceleration gain error ``sensor_gain`` (a measurement-chain alternative, with a prior
  penalty) and the combinations ``effect+sensor_gain`` of :data:`.candidates.COMBINED`;

weighs the residuals against the reading resolution (strokes 1/32 in, accelerations 0.25 g),
cross-validates leaving one frequency out, scores the models (likelihood with the noise
level floored at the resolution, plus a BIC penalty, :mod:`.core`) and names the best
effect, or ``"none"``.

Result: one :class:`Diagnosis` -- ``summary()`` (the JSON summary per machine) and ``plot()``
(residuals before/after; :mod:`.plot`), its readable account :func:`render` (:mod:`.text`) --
holding a
:class:`MachineDiagnosis` per machine with its ``baseline`` and ranked ``candidates``
(:class:`CandidateResult`: fitted ``params``, ``estimates`` with standard errors and bounds,
per-point model readings, metrics, ``score``), ``best_effect``, ``chosen``, ``gain``.

Modules: :mod:`.fit` (tables, surrogate, profile fits, cross-validation), :mod:`.candidates`,
:mod:`.nonlinear` (fast nonlinear steady states of :mod:`shakerctl.solvers.steady`),
:mod:`.core` (one machine), :mod:`.scope` (the candidates a machine can show), :mod:`.run`
(a file's machines, :mod:`.joint`), :mod:`.checks`, :mod:`.result`, :mod:`.text`, :mod:`.plot`.
"""

from shakerctl.analyses.diagnose.core import MARGIN, diagnose_machine, score
from shakerctl.analyses.diagnose.result import CandidateResult, Diagnosis, MachineDiagnosis
from shakerctl.analyses.diagnose.run import diagnose
from shakerctl.analyses.diagnose.text import render

__all__ = ["MARGIN", "CandidateResult", "Diagnosis", "MachineDiagnosis", "diagnose",
           "diagnose_machine", "render", "score"]
