"""The `aerograsp campaign` options: the argparse arguments (cheap to build with the CLI parser) and
`CampaignOptions`, the typed command line the campaign code takes, built once from the Namespace."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CampaignOptions", "add_arguments"]


@dataclass(frozen=True)
class CampaignOptions:
    """`aerograsp campaign MISSION.yaml --runs N --out DIR [...]` (see `add_arguments` for each)."""

    mission: Path
    runs: int
    out: Path
    vary: tuple[str, ...] = ()
    seed: int = 0  # run i flies with seed S + i
    workers: int | None = None  # None: the core count (with --address: the cluster's CPUs)
    engine: str = "local"  # local | ray
    address: str | None = None  # a Ray cluster to join
    resume: bool = False
    keep_logs: bool = False
    run_timeout_s: float | None = None  # None: each run's own time budget (gcs.campaign.budget)
    fresh_process: bool = False  # a new interpreter per flight instead of warm workers (local engine)

    @classmethod
    def from_namespace(cls, ns: argparse.Namespace) -> CampaignOptions:
        return cls(mission=Path(ns.mission), runs=int(ns.runs), out=Path(ns.out), vary=tuple(ns.vary),
                   seed=int(ns.seed), workers=ns.workers, engine=str(ns.engine), address=ns.address,
                   resume=bool(ns.resume), keep_logs=bool(ns.keep_logs),
                   run_timeout_s=None if ns.run_timeout is None else float(ns.run_timeout),
                   fresh_process=bool(ns.fresh_process))


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer (got {text!r})") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (got {value})")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})") from None
    if not (value > 0.0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0 (got {text})")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer (got {text!r})") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 (got {value})")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mission", type=Path, metavar="MISSION.yaml", help="the mission to fly many times (needs sim:)")
    p.add_argument("--runs", type=_positive_int, required=True, metavar="N", help="number of flights")
    p.add_argument("--vary", action="append", default=[], metavar="SPEC",
                   help="PATH=DIST, e.g. sim.wind.gust_std_m_s=uniform:0:1, sim.payload.position_m=disk:0.5, "
                        "sim.load_cell.bias_n=normal:0:0.2, choice:a,b,c, const:V (docs/campaigns.md); repeatable")
    p.add_argument("--seed", type=_seed, default=0, help="campaign seed: run i flies with seed S+i (default 0)")
    p.add_argument("--workers", type=_positive_int, metavar="K",
                   help="flights at once (default: the core count; with --address: the cluster's CPUs)")
    p.add_argument("--engine", choices=["local", "ray"], default="local",
                   help="local process pool (default) or Ray (pip install 'aerograsp[cluster]')")
    p.add_argument("--address", metavar="RAY_ADDRESS",
                   help="Ray cluster to join: auto or ray://HOST:10001 (default: start a local Ray)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="campaign directory: campaign.sqlite, report.md, report/, runs/")
    p.add_argument("--resume", action="store_true", help="continue the campaign in DIR, skipping finished seeds")
    p.add_argument("--keep-logs", action="store_true",
                   help="keep every run's flight log (tlog, signals); default: keep only mission and summary")
    p.add_argument("--run-timeout", type=_positive_float, metavar="S",
                   help="kill a flight that takes longer than S wall seconds (default: the mission's time budget, "
                        "the sum of its timeouts: limits, taken at real time, + 60 s start-up)")
    p.add_argument("--fresh-process", action="store_true",
                   help="fly every run in a new process (default: warm workers that fly run after run, "
                        "saving each flight's start-up; local engine only)")
