"""System identification of the kinematic model (6): k_i and tau_i per axis from velocity steps (7).

Sans-IO core: ``StepExperiment`` says which body-frame velocity setpoint to send at vehicle time t
and records the measured body velocity; ``fit_step_response`` applies the tangent (two-point) method
of (7): tau = 3/2 (t_63% - t_28%), k = y(inf) / u(inf), plus the dead time t_63% - tau - t_step.
``identify_vehicle`` flies the experiments over MAVLink through ``gcs.vehicle.proxy`` (the IO edge; imported
lazily) and ``main(args)`` is the ``aerograsp identify --connect URL`` hook.
"""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "AXES",
    "AxisFit",
    "IdentificationError",
    "StepExperiment",
    "fit_step_response",
    "format_table",
    "identify_vehicle",
    "main",
    "to_yaml_snippet",
]

AXES = ("x", "y", "z", "yaw")  # body-frame velocity components (FLU heading frame) and yaw rate


class IdentificationError(ValueError):
    """A step response that does not allow the fit (no step, no settling, no crossing)."""


@dataclass(frozen=True, slots=True)
class AxisFit:
    """Fit of one axis: gain k [-], time constant tau [s], dead time [s], and the fit residual."""

    axis: str
    k: float
    tau_s: float
    dead_time_s: float
    u_step: float
    y_final: float
    rms_residual: float  # RMS of (measured - first-order-with-dead-time model) after the step, same unit as y


def _crossing(t: NDArray[np.float64], r: NDArray[np.float64], level: float) -> float:
    """First time r crosses level (r rising), linearly interpolated."""
    above = np.nonzero(r >= level)[0]
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    t0, t1, r0, r1 = t[i - 1], t[i], r[i - 1], r[i]
    return float(t0 + (level - r0) * (t1 - t0) / (r1 - r0)) if r1 != r0 else float(t1)


def fit_step_response(
    t_s: ArrayLike, u: ArrayLike, y: ArrayLike, axis: str = "x", settle_fraction: float = 0.2
) -> AxisFit:
    """Fit (7) to one step response.

    Args:
        t_s: sample times [s], increasing.
        u: commanded input at each sample (a single step from its initial value).
        y: measured output at each sample (same unit as u).
        axis: name for messages and the result.
        settle_fraction: trailing fraction of the post-step samples averaged for y(inf).

    Raises:
        IdentificationError: no step in u, too few samples, or y never crosses 28 % / 63 %.
    """
    t, uu, yy = (np.asarray(a, dtype=float).ravel() for a in (t_s, u, y))
    if not (t.shape == uu.shape == yy.shape) or t.size < 10:
        msg = f"identify {axis}: need >= 10 samples of equal length t, u, y (got {t.size}, {uu.size}, {yy.size})"
        raise IdentificationError(msg)
    du = uu - uu[0]
    amp = du[np.argmax(np.abs(du))]
    if abs(amp) < 1e-9:
        msg = f"identify {axis}: the input has no step (max |u - u0| = {abs(amp):.3g})"
        raise IdentificationError(msg)
    i_step = int(np.nonzero(np.abs(du) >= 0.5 * abs(amp))[0][0])
    t_step = float(t[i_step])
    y0 = float(np.mean(yy[: max(1, i_step)]))
    post = slice(i_step, None)
    n_post = t.size - i_step
    n_tail = max(3, round(settle_fraction * n_post))
    if n_post < n_tail + 5:
        msg = f"identify {axis}: only {n_post} samples after the step at t = {t_step:.3f} s"
        raise IdentificationError(msg)
    u_inf = float(np.mean(uu[-n_tail:]) - uu[0])
    y_inf = float(np.mean(yy[-n_tail:]) - y0)
    if abs(y_inf) < 1e-6 * max(1.0, abs(u_inf)):
        msg = f"identify {axis}: the output did not move (y(inf) - y0 = {y_inf:.3g})"
        raise IdentificationError(msg)
    r = (yy[post] - y0) / y_inf
    tp = t[post]
    t28, t63 = _crossing(tp, r, 0.28), _crossing(tp, r, 0.63)
    if math.isnan(t28) or math.isnan(t63):
        msg = f"identify {axis}: the normalised response never reached 28 % / 63 % (max {float(np.max(r)):.2f})"
        raise IdentificationError(msg)
    tau = 1.5 * (t63 - t28)  # (7a)
    k = y_inf / u_inf  # (7b)
    dead = max(0.0, t63 - tau - t_step)
    model = np.where(tp - t_step < dead, 0.0, 1.0 - np.exp(-(tp - t_step - dead) / max(tau, 1e-9)))
    rms = float(np.sqrt(np.mean((yy[post] - y0 - y_inf * model) ** 2)))
    return AxisFit(axis, k, tau, dead, u_inf, y_inf + y0, rms)


@dataclass
class StepExperiment:
    """One velocity step on one axis, driven on vehicle time (sans-IO).

    The command is zero for ``pre_s`` after ``start(t)``, then ``amplitude`` on ``axis`` for
    ``hold_s``, then zero again for ``post_s`` (the vehicle brakes before the next axis).
    Body-frame (FLU heading frame) velocities in m/s, yaw rate in rad/s, counter-clockwise.
    """

    axis: str
    amplitude: float = 0.5
    pre_s: float = 1.5
    hold_s: float = 4.0
    post_s: float = 2.0
    t_start_s: float | None = None
    samples: list[tuple[float, float, float]] = field(default_factory=list)  # (t, u, y)

    def __post_init__(self) -> None:
        if self.axis not in AXES:
            msg = f"StepExperiment.axis: must be one of {AXES} (got {self.axis!r})"
            raise ValueError(msg)

    def start(self, t_s: float) -> None:
        self.t_start_s = t_s
        self.samples.clear()

    def _u(self, t_s: float) -> float:
        if self.t_start_s is None:
            return 0.0
        dt = t_s - self.t_start_s
        return self.amplitude if self.pre_s <= dt < self.pre_s + self.hold_s else 0.0

    def command(self, t_s: float) -> NDArray[np.float64]:
        """The setpoint (vx, vy, vz, yaw_rate) to send at t_s."""
        cmd = np.zeros(4)
        cmd[AXES.index(self.axis)] = self._u(t_s)
        return cmd

    def record(self, t_s: float, velocity_body: Sequence[float]) -> None:
        """Store a measurement (vx, vy, vz body FLU heading frame [m/s], yaw rate [rad/s]) during the step."""
        if self.t_start_s is None or t_s - self.t_start_s >= self.pre_s + self.hold_s:
            return
        self.samples.append((t_s, self._u(t_s), float(velocity_body[AXES.index(self.axis)])))

    def done(self, t_s: float) -> bool:
        return self.t_start_s is not None and t_s - self.t_start_s >= self.pre_s + self.hold_s + self.post_s

    def fit(self) -> AxisFit:
        if not self.samples:
            msg = f"identify {self.axis}: no samples were recorded"
            raise IdentificationError(msg)
        t, u, y = (np.array(c) for c in zip(*self.samples, strict=True))
        return fit_step_response(t, u, y, self.axis)


def format_table(fits: Sequence[AxisFit]) -> str:
    """Table-1-style text: direction, k_i, tau_i, plus dead time and residual."""
    lines = ["direction  k_i    tau_i (s)  dead time (s)  rms residual", "-" * 56]
    lines += [f"{f.axis:<10} {f.k:5.2f}  {f.tau_s:9.3f}  {f.dead_time_s:13.3f}  {f.rms_residual:12.4f}" for f in fits]
    return "\n".join(lines)


def to_yaml_snippet(fits: Sequence[AxisFit]) -> str:
    """A mission-usable YAML snippet (``mpc.model``); axes not identified keep Table 1's values."""
    from gcs.mpc.config import ModelGains

    base = ModelGains()
    k, tau = list(base.k), list(base.tau_s)
    for f in fits:
        i = AXES.index(f.axis)
        k[i], tau[i] = round(f.k, 4), round(f.tau_s, 4)
    axes = ", ".join(f.axis for f in fits)
    return (f"# identified by aerograsp identify, eq. (7); axes: {axes}\n"
            f"mpc:\n  model:\n    k: [{', '.join(map(str, k))}]\n    tau_s: [{', '.join(map(str, tau))}]\n")


async def identify_vehicle(url: str, axes: Sequence[str], *, altitude_m: float = 2.0, amplitude: float = 0.5,
                           pre_s: float = 1.5, hold_s: float = 4.0, post_s: float = 2.0,
                           connect_timeout_s: float = 15.0, link_options: dict[str, Any] | None = None,
                           ) -> list[AxisFit]:
    """Fly the step experiments over MAVLink on a vehicle of the default profile (PX4) and fit each axis.

    Sequence: wait for a heartbeat, stream a zero body velocity, external control (PX4 OFFBOARD), arm, climb to
    ``altitude_m`` above the start, one ``StepExperiment`` per axis (body-frame velocity steps of
    ``amplitude`` m/s, yaw-rate step of ``amplitude`` rad/s; ``pre_s``/``hold_s``/``post_s`` as in
    ``StepExperiment``), then land and wait for disarm.
    Samples are the vehicle's LOCAL_POSITION_NED / ATTITUDE telemetry, on vehicle time.

    Raises:
        gcs.link.LinkError: connection, command or time-out failures.
        IdentificationError: a response that cannot be fitted.
    """
    from gcs.autopilot import FlightMode
    from gcs.link import LinkError, MavConnection
    from gcs.vehicle.proxy import Vehicle
    from mavlink_dialect.codec import dialect

    async with await MavConnection.open(url, **(link_options or {})) as conn:
        vehicle = Vehicle(conn)
        await vehicle.wait_connected(timeout_s=connect_timeout_s)
        await vehicle.wait_until(lambda s: not math.isnan(s.position_t_s), connect_timeout_s, "local position")
        with contextlib.suppress(LinkError):  # a vehicle may refuse: its default rate is used
            await vehicle.set_message_rate(dialect.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50.0)
        z0 = vehicle.state.altitude_m
        fits: list[AxisFit] = []
        try:
            # the autopilot wants a live setpoint stream before it grants external control
            t_ready = vehicle.state.position_t_s + vehicle.profile.setpoints.stream_before_external_s
            while vehicle.state.position_t_s < t_ready:
                vehicle.set_velocity_body([0.0, 0.0, 0.0])
                await _next_sample(vehicle)
            await vehicle.set_mode(FlightMode.EXTERNAL)
            await vehicle.arm()
            while vehicle.state.altitude_m < z0 + altitude_m:
                vehicle.set_velocity_body([0.0, 0.0, 0.8])
                await _next_sample(vehicle)
            for axis in axes:
                exp = StepExperiment(axis, amplitude=amplitude, pre_s=pre_s, hold_s=hold_s, post_s=post_s)
                exp.start(vehicle.state.position_t_s)
                while not exp.done(t := vehicle.state.position_t_s):
                    cmd = exp.command(t)
                    vehicle.set_velocity_body(cmd[:3], float(cmd[3]))
                    exp.record(t, _body_velocity(vehicle.state))
                    await _next_sample(vehicle)
                fits.append(exp.fit())
        finally:
            if vehicle.state.armed:
                vehicle.set_velocity_body([0.0, 0.0, 0.0])
                await _land(vehicle)
                vehicle.stop_setpoints()
                await vehicle.wait_until(lambda s: not s.armed, 60.0, "disarm after landing")
            vehicle.stop_setpoints()
            vehicle.close()
        return fits


async def _land(vehicle: Any, attempts: int = 3) -> None:
    """MAV_CMD_NAV_LAND, asked again when a busy link loses every ack of one round."""
    from gcs.link import CommandTimeout

    for k in range(attempts):
        try:
            await vehicle.land()
            return
        except CommandTimeout:
            if k == attempts - 1:
                raise


async def _next_sample(vehicle: Any, timeout_s: float = 2.0) -> None:
    t_prev = vehicle.state.position_t_s
    await vehicle.wait_until(lambda s: s.position_t_s > t_prev, timeout_s, "next LOCAL_POSITION_NED")


def _body_velocity(state: Any) -> tuple[float, float, float, float]:
    """(vx, vy, vz) in the yaw-rotated body frame and the yaw rate, from ENU telemetry."""
    c, s = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
    v = state.velocity_enu_m_s
    return (c * v[0] + s * v[1], -s * v[0] + c * v[1], float(v[2]), float(state.body_rates_flu_rad_s[2]))


def main(args: Any) -> int:
    """CLI hook for ``aerograsp identify --connect URL [--output FILE.yaml] [--axes x,y,z,yaw]``.

    Exit codes: 0 identified; 1 a response could not be fitted; 2 bad usage; 3 link failure.
    """
    import asyncio

    axes = [a.strip() for a in str(getattr(args, "axes", None) or ",".join(AXES)).split(",") if a.strip()]
    bad = [a for a in axes if a not in AXES]
    if bad or not axes:
        print(f"identify: --axes must be a non-empty subset of {','.join(AXES)} (got {','.join(bad)})",
              file=sys.stderr)
        return 2
    from gcs.link import LinkError
    from gcs.link.signing_options import SigningKeyError, link_signing_options

    try:
        options = link_signing_options(args.signing_key, args.require_signing)
    except SigningKeyError as exc:
        print(f"identify: {exc}", file=sys.stderr)
        return 2
    try:
        fits = asyncio.run(identify_vehicle(str(args.connect), axes, link_options=options))
    except IdentificationError as exc:
        print(f"identify: {exc}", file=sys.stderr)
        return 1
    except (LinkError, OSError) as exc:
        print(f"identify: link failure on {args.connect}: {exc}", file=sys.stderr)
        return 3
    print(format_table(fits))
    snippet = to_yaml_snippet(fits)
    output = getattr(args, "output", None)
    if output:
        Path(output).write_text(snippet)
    else:
        print(snippet, end="")
    return 0
