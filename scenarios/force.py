"""`aerograsp scenario force`: the force controller's closed-loop response (paper Fig. 6).

A 1-D plant: the vehicle (mass m, thrust through a first-order lag, 100 Hz zero-order hold) rests
on the jamming gripper, whose contact force is hil_sim's UG model (the same F_ug and beta code the
simulator uses), plus a small contact damping; the load cell samples the force at 100 Hz with
Gaussian noise. z(0) = 0 at first touch, dz/dt(0) = -0.1 m/s (ENU: descending), nominal force 2 N;
the controller closes at steady state and the run goes on through >= 15 s of jamming. The same run
with sign(s) instead of sat(s) is reported for comparison, and, for reference, with the authors' two
other contact models (eq. (1) literally, and their later blend).
"""

from __future__ import annotations

import json
import math
import random
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from aerocommon.constants import STANDARD_GRAVITY_M_S2, ExitCode
from gcs.force.config import ForceControlConfig
from gcs.force.controller import ForceCommand, ForceController
from hil_sim.physics.gripper import UgGripper, UgParams
from scenarios.options import ScenarioOptions

__all__ = ["ForcePlant", "ScenarioRun", "main", "run_force_scenario", "scenario_summary"]


class ForcePlant:
    """Vertical vehicle dynamics on the UG contact (ENU, contact surface at z = 0)."""

    def __init__(self, gripper: UgGripper, mass_kg: float = 1.84, z0_m: float = 0.0, vz0_m_s: float = -0.1,
                 thrust_lag_s: float = 0.03, damping_n_s_m: float = 2.0, noise_n: float = 0.02,
                 latency_samples: int = 0, seed: int = 0, g0_m_s2: float = STANDARD_GRAVITY_M_S2,
                 ground_z_m: float | None = 0.0) -> None:
        self.gripper = gripper
        self.mass_kg, self.g0 = mass_kg, g0_m_s2
        self.z_m, self.vz_m_s, self.az_m_s2 = z0_m, vz0_m_s, 0.0
        self.thrust_lag_s, self.damping_n_s_m = thrust_lag_s, damping_n_s_m
        self.noise_n = noise_n
        self.ground_z_m = ground_z_m              # None: no surface below (free flight)
        self.payload_kg = 0.0
        self._rng = random.Random(seed)
        self._thrust_cmd_n = self._thrust_n = mass_kg * g0_m_s2
        self._pipe = [0.0] * latency_samples
        self.contact_force_n = 0.0

    def set_thrust(self, thrust_n: float) -> None:
        self._thrust_cmd_n = thrust_n

    def attach_payload(self, mass_kg: float) -> None:
        """Payload hangs below the membrane (lifted): adds mass, the load cell reads its pull."""
        self.payload_kg = mass_kg
        self.ground_z_m = None

    def step(self, dt_s: float) -> None:
        self._thrust_n += (self._thrust_cmd_n - self._thrust_n) * (1.0 - math.exp(-dt_s / self.thrust_lag_s))
        f = 0.0
        if self.ground_z_m is not None:
            x = self.ground_z_m - self.z_m
            if self.gripper.in_contact(x):
                f = max(0.0, self.gripper.force_n(x) - self.damping_n_s_m * self.vz_m_s)
        self.contact_force_n = f
        m = self.mass_kg + self.payload_kg
        self.az_m_s2 = (self._thrust_n + f - m * self.g0) / m
        self.vz_m_s += self.az_m_s2 * dt_s            # semi-implicit Euler
        self.z_m += self.vz_m_s * dt_s
        self.gripper.step(dt_s)

    def load_cell_n(self) -> float:
        """True membrane force (compression +; a hanging payload pulls: -m_p (g0 + a)) plus noise."""
        true = self.contact_force_n - self.payload_kg * (self.g0 + self.az_m_s2)
        self._pipe.append(true + self._rng.gauss(0.0, self.noise_n))
        return self._pipe.pop(0)


@dataclass(slots=True)
class ScenarioRun:
    t_s: list[float] = field(default_factory=list)
    f_m_n: list[float] = field(default_factory=list)
    f_true_n: list[float] = field(default_factory=list)
    z_m: list[float] = field(default_factory=list)
    u_t_n: list[float] = field(default_factory=list)
    beta: list[float] = field(default_factory=list)
    close_time_s: float | None = None
    closed_time_s: float | None = None
    contact_time_s: float | None = None
    commands: list[ForceCommand] = field(default_factory=list)


def run_force_scenario(config: ForceControlConfig | None = None, *, duration_s: float = 25.0,
                       seed: int = 0, ug: UgParams | None = None, noise_n: float = 0.02,
                       thrust_lag_s: float = 0.03, latency_samples: int = 0,
                       physics_dt_s: float = 0.001, control_dt_s: float = 0.01,
                       beta_model_tau_s: float | None = None) -> ScenarioRun:
    """Closed loop of Fig. 6; returns the 100 Hz time series and the event times.

    `beta_model_tau_s`: the controller sees the gripper's own beta estimate, eq. (2) with this time
    constant run from the close command (a real gripper's controller does not know the filler's T);
    None: the plant's true beta.
    """
    cfg = config if config is not None else ForceControlConfig()
    n_sub = round(control_dt_s / physics_dt_s)
    if abs(n_sub * physics_dt_s - control_dt_s) > 1e-12 or n_sub < 1:
        msg = f"control_dt_s must be a multiple of physics_dt_s (got {control_dt_s} / {physics_dt_s})"
        raise ValueError(msg)
    gripper = UgGripper(ug)
    plant = ForcePlant(gripper, mass_kg=cfg.empty_mass_kg, thrust_lag_s=thrust_lag_s, noise_n=noise_n,
                       latency_samples=latency_samples, seed=seed, g0_m_s2=cfg.g0_m_s2)
    ctl = ForceController(cfg)
    ctl.reset(0.0)
    run = ScenarioRun()
    beta_est = 1.0
    for k in range(round(duration_s / control_dt_s) + 1):
        t = k * control_dt_s
        f_m = plant.load_cell_n()
        if beta_model_tau_s is not None and k > 0:
            target = 0.0 if run.close_time_s is not None else 1.0
            beta_est = target + (beta_est - target) * math.exp(-control_dt_s / beta_model_tau_s)
        beta = gripper.beta if beta_model_tau_s is None else beta_est
        cmd = ctl.step(t, f_m, plant.z_m, plant.vz_m_s, beta=beta, gripper_state=int(gripper.state))
        if cmd.close_gripper and run.close_time_s is None:
            run.close_time_s = t
            gripper.command(True)
        if cmd.closed and run.closed_time_s is None:
            run.closed_time_s = t
        if cmd.contact and run.contact_time_s is None:
            run.contact_time_s = t
        plant.set_thrust(cmd.thrust_n)
        run.t_s.append(t)
        run.f_m_n.append(f_m)
        run.f_true_n.append(plant.contact_force_n)
        run.z_m.append(plant.z_m)
        run.u_t_n.append(cmd.thrust_n)
        run.beta.append(gripper.beta)
        run.commands.append(cmd)
        for _ in range(n_sub):
            plant.step(physics_dt_s)
    return run


def _settle_time(run: ScenarioRun, nominal_n: float, band_n: float) -> float | None:
    """First time from which f_m stays within nominal +- band until the close command (or the end)."""
    end = run.close_time_s if run.close_time_s is not None else run.t_s[-1]
    start: float | None = None
    for t, f in zip(run.t_s, run.f_m_n, strict=True):
        if t > end:
            break
        if abs(f - nominal_n) <= band_n:
            start = t if start is None else start
        else:
            start = None
    return start


def scenario_summary(run: ScenarioRun, nominal_n: float = 2.0, band_n: float = 0.1) -> dict[str, Any]:
    """The summary keys of issue 5 for one run (None where an event never happened)."""
    settle = _settle_time(run, nominal_n, band_n)
    after = [i for i, t in enumerate(run.t_s) if settle is not None and t >= settle]
    rms = math.sqrt(sum((run.f_m_n[i] - nominal_n) ** 2 for i in after) / len(after)) if after else None
    rms_true = (math.sqrt(sum((run.f_true_n[i] - nominal_n) ** 2 for i in after) / len(after))
                if after else None)
    jam = [i for i, t in enumerate(run.t_s) if run.close_time_s is not None and t >= run.close_time_s]
    duration = run.t_s[-1] - run.t_s[0]
    tv = sum(abs(run.u_t_n[i] - run.u_t_n[i - 1]) for i in range(1, len(run.u_t_n)))
    return {
        "settle_time_s": settle,
        "close_time_s": run.close_time_s,
        "closed_time_s": run.closed_time_s,
        "force_rms_error_n": rms,
        "force_rms_error_true_n": rms_true,
        "force_max_n": max(run.f_m_n[i] for i in after) if after else None,
        "force_min_during_jam_n": min(run.f_m_n[i] for i in jam) if jam else None,
        "jam_duration_s": (run.t_s[-1] - run.close_time_s) if run.close_time_s is not None else 0.0,
        "descent_during_jam_m": (run.z_m[jam[0]] - run.z_m[-1]) if jam else None,
        "chatter_index": tv / duration if duration > 0 else 0.0,
    }


def build_summary(seed: int = 0, duration_s: float = 25.0) -> tuple[dict[str, Any], ScenarioRun, ScenarioRun]:
    # Fig. 6 is the printed law; the GCS's default in contact (the direct law) is reported beside it
    base = ForceControlConfig(contact_law="position")
    run_sat = run_force_scenario(base, duration_s=duration_s, seed=seed)
    run_sign = run_force_scenario(base.model_copy(update={"switching": "sign"}), duration_s=duration_s, seed=seed)
    summary: dict[str, Any] = {"scenario": "force", **scenario_summary(run_sat)}
    summary["sign"] = scenario_summary(run_sign)
    ch_sat, ch_sign = summary["chatter_index"], summary["sign"]["chatter_index"]
    summary["chatter_ratio_sign_over_sat"] = ch_sign / ch_sat if ch_sat > 0 else math.inf
    laws: tuple[Literal["eq1", "blend"], ...] = ("eq1", "blend")
    summary["other_contact_models"] = {
        law: scenario_summary(run_force_scenario(base, duration_s=duration_s, seed=seed,
                                                 ug=UgParams(force_law=law)))
        for law in laws
    }
    summary["direct_contact_law"] = scenario_summary(run_force_scenario(ForceControlConfig(), duration_s=duration_s,
                                                                        seed=seed))
    summary["setup"] = {"contact_law": base.contact_law, "mass_kg": base.empty_mass_kg, "nominal_force_n": base.nominal_force_n,
                        "vz0_m_s": -0.1, "load_cell_noise_n": 0.02, "thrust_lag_s": 0.03,
                        "ug_time_constant_s": UgParams().time_constant_s, "seed": seed}
    return summary, run_sat, run_sign


def plot_runs(run_sat: ScenarioRun, run_sign: ScenarioRun, path: Path, nominal_n: float = 2.0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    ax[0].plot(run_sat.t_s, run_sat.f_m_n, lw=0.8, label="f_m (sat)")
    ax[0].axhline(nominal_n, color="k", ls=":", lw=0.8, label="nominal")
    ax[0].set_ylabel("f_m [N]")
    ax[1].plot(run_sat.t_s, [1000.0 * z for z in run_sat.z_m], lw=0.8)
    ax[1].set_ylabel("z [mm] (ENU)")
    ax[2].plot(run_sign.t_s, run_sign.u_t_n, lw=0.5, color="tab:red", alpha=0.5, label="u_T sign(s)")
    ax[2].plot(run_sat.t_s, run_sat.u_t_n, lw=0.8, label="u_T sat(s)")
    ax[2].set_ylabel("u_T [N]")
    ax[3].plot(run_sat.t_s, run_sat.beta, lw=0.8)
    ax[3].set_ylabel("beta [-]")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        if run_sat.close_time_s is not None:
            a.axvline(run_sat.close_time_s, color="g", ls="--", lw=0.8)
        a.grid(True, lw=0.3)
    ax[0].legend(loc="upper right")
    ax[2].legend(loc="upper right")
    fig.suptitle("Force control closed loop (Fig. 6): close at the green line")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(opts: ScenarioOptions) -> int:
    """``aerograsp scenario force``: the summary to ``opts.summary`` (else stdout), the figure to ``opts.plot``."""
    summary, run_sat, run_sign = build_summary(seed=opts.seed)
    text = json.dumps(summary, indent=2)
    if opts.summary is not None:
        opts.summary.write_text(text + "\n")
    else:
        print(text)
    if opts.plot is not None:
        plot_runs(run_sat, run_sign, opts.plot)
    return ExitCode.OK
