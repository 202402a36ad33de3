"""`ScenarioOptions`: the typed options of one `aerograsp scenario` command.

`scenarios.cli` builds it once from the parsed command line; `scenarios.mpc.main` and
`scenarios.force.main` read only this, never the `argparse.Namespace`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

__all__ = ["SCENARIO_NAMES", "SOLVERS", "ScenarioOptions"]

SCENARIO_NAMES = ("1", "2", "3", "force")
SOLVERS = ("panoc", "ipopt")


@dataclass(frozen=True, slots=True)
class ScenarioOptions:
    """Which scenario to run and where its outputs go.

    Attributes:
        which: "1", "2", "3" (the MPC's, Figs. 7-9) or "force" (Fig. 6).
        summary: write the summary JSON here (force: None prints it instead).
        plot: write the figure here (PNG, PDF or SVG by suffix).
        solver: the MPC's solver for scenarios 1-3.
        seed: the force scenario's load-cell noise seed.
    """

    which: str
    summary: Path | None = None
    plot: Path | None = None
    solver: Literal["panoc", "ipopt"] = "panoc"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.which not in SCENARIO_NAMES:
            msg = f"scenario: must be one of {', '.join(SCENARIO_NAMES)} (got {self.which!r})"
            raise ValueError(msg)
        if self.solver not in SOLVERS:
            msg = f"scenario --solver: must be one of {', '.join(SOLVERS)} (got {self.solver!r})"
            raise ValueError(msg)
