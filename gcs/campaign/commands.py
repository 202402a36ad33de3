"""`aerograsp campaign`: check the specs, draw the runs, fly them on an engine, store, report.

`campaign_main(args)` builds `CampaignOptions` from the parsed command line once; `run_campaign(options)`
does the work. Exit codes (`aerocommon.constants.ExitCode`): OK every requested run finished (whatever
the flights' outcomes: those are the data); FAILED the campaign was interrupted (SIGINT/SIGTERM;
finished runs are kept, `--resume` continues); BAD_INPUT (mission file, a `--vary` spec, an --out
directory holding a different campaign, no Ray).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import signal
import sys
import time
from pathlib import Path
from types import FrameType
from typing import Any

from aerocommon.constants import ExitCode
from gcs.campaign.args import CampaignOptions
from gcs.campaign.budget import describe_timeouts, run_timeout_s
from gcs.campaign.engines import RayUnavailable, default_workers, run_local, run_ray
from gcs.campaign.progress import CampaignProgress
from gcs.campaign.report import wilson_interval, write_report
from gcs.campaign.runner import RunResult, RunTask
from gcs.campaign.sampling import run_seed, sample_run
from gcs.campaign.spec import (
    SimChecker,
    VaryError,
    VarySpec,
    apply_overrides,
    check_specs,
    effective_tree,
    get_path,
    parse_vary,
)
from gcs.campaign.store import CampaignStore
from gcs.mission.errors import MissionFileError

__all__ = ["campaign_main", "plan_tasks", "run_campaign"]


class _Stop(Exception):
    """SIGTERM arrived: unwind like Ctrl-C (flights are stopped, finished rows are already stored)."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _Stop(f"signal {signum}")


def plan_tasks(data: dict[str, Any], effective: dict[str, Any], specs: list[VarySpec], seed: int, runs: int,
               out: Path, skip: set[int], keep_logs: bool, timeout_s: float | None,
               check: SimChecker | None = None, file: str = "<mission>") -> list[RunTask]:
    """The runs still to fly: run i gets seed S+i and the values drawn from that seed alone.

    ``timeout_s`` None: each run's time-out follows from its own mission's time budget (`budget`). With
    ``check``, every run's mission is validated before anything flies (a normal draw outside a field's
    bounds is `VaryError`, naming the seed and the values).
    """
    tasks = []
    for i in range(runs):
        s = run_seed(seed, i)
        if s in skip:
            continue
        params = sample_run(specs, effective, s)
        run_dir = out / "runs" / f"seed_{s}"
        header = (f"# aerograsp campaign run {i} (campaign seed {seed}): fly alone with\n"
                  f"#   aerograsp run {run_dir / 'mission.yaml'} --seed {s}\n"
                  f"# overrides: {json.dumps(params)}\n")
        mission = apply_overrides(data, params, effective)
        if check is not None:
            try:
                effective_tree(mission, file, check)
            except MissionFileError as exc:
                raise VaryError(f"run seed {s} draws {json.dumps(params)}: {exc}") from None
        limit_s = timeout_s if timeout_s is not None else run_timeout_s(mission)
        tasks.append(RunTask(index=i, seed=s, params=params, mission=mission, run_dir=str(run_dir),
                             keep_logs=keep_logs, timeout_s=limit_s, header=header))
    return tasks


def _meta(options: CampaignOptions, specs: list[VarySpec], effective: dict[str, Any]) -> dict[str, Any]:
    text = options.mission.read_bytes()
    centres: dict[str, Any] = {}
    for s in specs:
        if s.dist.kind == "disk":
            centres[s.name] = get_path(effective, s.dist.around or s.path)
    sim = effective.get("sim") or {}
    return {"mission_file": str(options.mission), "mission_sha256": hashlib.sha256(text).hexdigest(),
            "mission_name": effective.get("name"), "specs": [s.text for s in specs], "seed": options.seed,
            "centres": centres, "true_mass_kg": (sim.get("payload") or {}).get("mass_kg")}


def _same_campaign(old: dict[str, Any], new: dict[str, Any]) -> str | None:
    for key, what in (("mission_sha256", "the mission file's content"), ("specs", "the --vary specs"),
                      ("seed", "the campaign seed")):
        if key in old and old[key] != new[key]:
            return f"{what} differ from the campaign stored there ({old[key]!r} vs {new[key]!r})"
    return None


def _composition_sim_checker() -> SimChecker:
    # The `sim:` section is the simulator's model, which only the composition root may import; a
    # campaign always flies the bundled simulator, so it borrows the root's validator (as `run` does).
    from gcs.composition import sim_config

    return sim_config


def campaign_main(args: argparse.Namespace, sim_checker: SimChecker | None = None) -> ExitCode:
    """Fly a Monte-Carlo campaign of one mission; results in DIR/campaign.sqlite and DIR/report.md."""
    return run_campaign(CampaignOptions.from_namespace(args), sim_checker)


def run_campaign(options: CampaignOptions, sim_checker: SimChecker | None = None) -> ExitCode:
    """`campaign_main` on typed options; `sim_checker` defaults to the composition root's `sim_config`."""
    prog = "aerograsp campaign"
    check = sim_checker or _composition_sim_checker()
    try:
        specs = [parse_vary(t) for t in options.vary]
        data, effective = check_specs(options.mission, specs, check)
    except (VaryError, MissionFileError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    if effective.get("sim") is None:
        print(f"{prog}: {options.mission}: $.sim: a campaign flies the bundled simulator; the mission has no sim: "
              "section", file=sys.stderr)
        return ExitCode.BAD_INPUT
    if options.engine == "local" and options.address:
        print(f"{prog}: --address needs --engine ray", file=sys.stderr)
        return ExitCode.BAD_INPUT
    if options.engine == "ray":
        try:
            import ray  # noqa: F401
        except ModuleNotFoundError:
            print(f"{prog}: --engine ray needs Ray: pip install 'aerograsp[cluster]'", file=sys.stderr)
            return ExitCode.BAD_INPUT
    out = options.out
    try:  # every run drawn and checked before the directory is touched
        planned = plan_tasks(data, effective, specs, options.seed, options.runs, out, set(), options.keep_logs,
                             options.run_timeout_s, check, str(options.mission))
    except VaryError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    meta = _meta(options, specs, effective)
    store = CampaignStore(out / "campaign.sqlite")
    try:
        old, finished = store.meta(), store.finished_seeds()
        if finished and not options.resume:
            print(f"{prog}: {out} already holds a campaign with {len(finished)} finished run(s); give --resume "
                  "to continue it or another --out", file=sys.stderr)
            return ExitCode.BAD_INPUT
        if options.resume and (why := _same_campaign(old, meta)):
            print(f"{prog}: cannot --resume {out}: {why}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        meta.update(runs=max(options.runs, int(old.get("runs", 0))), engine=options.engine,
                    run_timeout_s=sorted({t.timeout_s for t in planned}))
        store.set_meta(meta)
        tasks = [t for t in planned if t.seed not in finished]
        if finished:
            print(f"{prog}: resuming {out}: {len(planned) - len(tasks)} run(s) already finished, {len(tasks)} to fly",
                  file=sys.stderr)
        return _fly(options, store, tasks, meta, out)
    finally:
        store.close()


def _fly(options: CampaignOptions, store: CampaignStore, tasks: list[RunTask], meta: dict[str, Any],
         out: Path) -> ExitCode:
    stored = store.runs()
    workers = options.workers or default_workers()
    slots = min(workers, default_workers())  # a core-hour is a core's hour: 4 slots on 2 cores are 2 cores
    flown: list[RunResult] = []
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    t0 = time.monotonic()
    interrupted = False
    with CampaignProgress(len(stored) + len(tasks), len(stored), sum(r["success"] for r in stored)) as bar:
        def on_result(r: RunResult) -> None:
            store.add(r)  # one transaction per finished run
            flown.append(r)
            bar.advance(r.success)

        try:
            if options.engine == "ray":
                slots = run_ray(tasks, options.workers, options.address, on_result)
            else:
                run_local(tasks, workers, on_result, fresh_process=options.fresh_process, campaign_dir=out)
        except (KeyboardInterrupt, _Stop):
            interrupted = True
        except RayUnavailable as exc:
            print(f"aerograsp campaign: {exc}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        finally:
            signal.signal(signal.SIGTERM, previous)
    elapsed_s = time.monotonic() - t0
    runs = store.runs()
    n, k = len(runs), sum(int(r["success"]) for r in runs)
    lo, hi = wilson_interval(k, n)
    lines = [f"runs finished {n}/{meta['runs']}; success {k}/{n} = {100 * k / max(n, 1):.1f} % "
             f"(95 % Wilson {100 * lo:.1f}-{100 * hi:.1f} %)"]
    if flown:
        per_core_h = len(flown) / (elapsed_s / 3600.0 * slots)
        lines.append(f"this session: {len(flown)} run(s) in {elapsed_s:.0f} s on {slots} slot(s): "
                     f"{len(flown) / elapsed_s * 3600.0:.1f} runs/h, {per_core_h:.1f} runs per core-hour")
    lines.append(describe_timeouts((t.timeout_s for t in tasks), options.run_timeout_s is not None))
    report = write_report(out, runs, meta, footer="\n\n".join(lines))
    lines.append(f"report: {report}")
    print("\n".join(lines))
    if interrupted:
        print(f"aerograsp campaign: interrupted; {n} finished run(s) kept in {store.path}; continue with --resume",
              file=sys.stderr)
        return ExitCode.FAILED
    return ExitCode.OK
