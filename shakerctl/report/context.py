"""What the report's section builders share (:class:`Context`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shakerctl.model.scenario import Scenario


@dataclass
class Context:
    """What the section builders share: the scenario, the data file, and result objects
    already computed (so that two sections reading one analysis run it once)."""

    scenario: Scenario
    data_path: Path | None
    results: dict[str, Any] = field(default_factory=dict)
    data_given: bool = False  #: the data file came from ``--data``, not the scenario

    def get(self, key: str, make: Callable[[], Any]) -> Any:
        if key not in self.results:
            self.results[key] = make()
        return self.results[key]
