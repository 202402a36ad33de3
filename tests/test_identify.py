"""System identification (7): the tangent method on step responses, the sans-IO experiment, the command."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from aerocommon.constants import ExitCode
from gcs import cli
from gcs.mpc import ModelGains, MpcConfig
from gcs.mpc.ocp import euler_step
from gcs.sysid.command import IdentifyOptions, format_table, to_yaml_snippet
from gcs.sysid.experiment import StepExperiment
from gcs.sysid.fit import AXES, IdentificationError, fit_records, fit_step_response
from gcs.sysid.fly import body_velocity
from gcs.vehicle.state import VehicleState


def first_order(t: np.ndarray, k: float, tau: float, t_step: float, amp: float, dead: float = 0.0) -> np.ndarray:
    s = np.clip(t - t_step - dead, 0.0, None)
    return k * amp * (1.0 - np.exp(-s / tau))


class TestFit:
    def test_that_an_exact_first_order_response_gives_back_k_and_tau(self) -> None:
        t = np.arange(0.0, 6.0, 0.005)
        u = np.where(t >= 1.0, 0.8, 0.0)
        y = first_order(t, 0.9, 0.51, 1.0, 0.8)
        fit = fit_step_response(t, u, y, "x")
        # 3/2 (t63 - t28) = 1.5 tau ln(0.72/0.37) = 0.9987 tau for an exact exponential
        assert fit.tau_s == pytest.approx(0.51 * 1.5 * np.log(0.72 / 0.37), rel=2e-3)
        assert fit.k == pytest.approx(0.9, rel=2e-3)
        assert fit.dead_time_s == pytest.approx(0.0, abs=0.01)
        assert fit.rms_residual < 0.01

    def test_that_a_dead_time_and_noise_are_tolerated(self) -> None:
        rng = np.random.default_rng(3)
        t = np.arange(0.0, 6.0, 0.02)
        u = np.where(t >= 1.0, -0.5, 0.0)
        y = first_order(t, 1.0, 0.40, 1.0, -0.5, dead=0.1) + 0.2 + rng.normal(0.0, 0.005, t.size)
        y[t < 1.0] = 0.2 + rng.normal(0.0, 0.005, int(np.sum(t < 1.0)))
        fit = fit_step_response(t, u, y, "z")
        assert fit.tau_s == pytest.approx(0.40, rel=0.1)
        assert fit.k == pytest.approx(1.0, rel=0.05)
        assert fit.dead_time_s == pytest.approx(0.1, abs=0.05)

    def test_that_no_step_is_reported_by_axis(self) -> None:
        t = np.arange(0.0, 2.0, 0.1)
        with pytest.raises(IdentificationError, match="identify yaw: the input has no step"):
            fit_step_response(t, np.zeros_like(t), np.zeros_like(t), "yaw")

    def test_that_a_flat_output_is_reported(self) -> None:
        t = np.arange(0.0, 4.0, 0.05)
        with pytest.raises(IdentificationError, match="did not move"):
            fit_step_response(t, np.where(t > 1, 1.0, 0.0), np.zeros_like(t), "y")

    def test_that_records_fit_like_the_arrays_they_hold(self) -> None:
        t = np.arange(0.0, 6.0, 0.01)
        u = np.where(t >= 1.0, 0.5, 0.0)
        y = first_order(t, 0.8, 0.3, 1.0, 0.5)
        records = [(float(a), float(b), float(c)) for a, b, c in zip(t, u, y, strict=True)]
        assert fit_records("x", records) == fit_step_response(t, u, y, "x")
        with pytest.raises(IdentificationError, match="identify z: no samples"):
            fit_records("z", [])


class TestExperiment:
    @pytest.mark.parametrize("axis", AXES)
    def test_that_the_experiment_identifies_the_model_of_table_1(self, axis: str) -> None:
        # The plant is the MPC's own model (6) at 100 Hz, with Table 1's k and tau.
        cfg = MpcConfig(ts_s=0.01)
        exp = StepExperiment(axis, amplitude=0.6)
        x = np.zeros(8)
        t = 0.0
        exp.start(t)
        while not exp.done(t):
            exp.record(t, x[4:8])
            x = np.array(euler_step(x, exp.command(t), cfg)).ravel()
            t = round(t + 0.01, 10)
        fit = exp.fit()
        i = AXES.index(axis)
        assert fit.k == pytest.approx(ModelGains().k[i], rel=0.02)
        assert fit.tau_s == pytest.approx(ModelGains().tau_s[i], rel=0.03)

    def test_that_commands_follow_the_schedule(self) -> None:
        exp = StepExperiment("y", amplitude=0.3, pre_s=1.0, hold_s=2.0, post_s=1.0)
        assert exp.command(0.5).tolist() == [0, 0, 0, 0]  # not started
        exp.start(10.0)
        assert exp.command(10.5).tolist() == [0, 0, 0, 0]
        assert exp.command(11.5).tolist() == [0, 0.3, 0, 0]
        assert exp.command(13.5).tolist() == [0, 0, 0, 0]
        assert not exp.done(13.9) and exp.done(14.0)


class TestOutput:
    def test_that_the_yaml_snippet_loads_into_the_mpc_config(self) -> None:
        t = np.arange(0.0, 6.0, 0.01)
        u = np.where(t >= 1.0, 0.5, 0.0)
        fit = fit_step_response(t, u, first_order(t, 0.95, 0.6, 1.0, 0.5), "z")
        doc = yaml.safe_load(to_yaml_snippet([fit]))
        model = ModelGains(**doc["mpc"]["model"])
        assert model.k[2] == pytest.approx(0.95, rel=1e-3)
        assert model.tau_s[2] == pytest.approx(0.6, rel=3e-3)
        assert model.tau_s[0] == 0.51  # not identified: Table 1
        assert "z" in format_table([fit])


class TestCommand:
    def test_that_bad_axes_are_a_usage_error(self, capsys: pytest.CaptureFixture[str]) -> None:
        assert cli.main(["identify", "--connect", "udpin:127.0.0.1:0", "--axes", "x,roll"]) == ExitCode.BAD_INPUT
        assert "--axes must be a non-empty subset of x,y,z,yaw (got roll)" in capsys.readouterr().err

    def test_that_an_unknown_autopilot_is_a_usage_error(self, capsys: pytest.CaptureFixture[str]) -> None:
        assert cli.main(["identify", "--connect", "udpin:127.0.0.1:0", "--autopilot", "nope"]) == ExitCode.BAD_INPUT
        assert "'nope'" in capsys.readouterr().err

    def test_that_a_bad_key_is_a_usage_error_before_any_socket(self, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
        rc = cli.main(["identify", "--connect", "udpin:127.0.0.1:0", "--signing-key", str(tmp_path / "none.key")])
        assert rc == ExitCode.BAD_INPUT and "cannot read" in capsys.readouterr().err

    def test_that_the_options_are_the_parsed_command_line(self, tmp_path: Path) -> None:
        ns = cli.build_parser().parse_args(["identify", "--connect", "udpin:0.0.0.0:14540", "--axes", " z, yaw ",
                                            "--output", str(tmp_path / "m.yaml"), "--require-signing"])
        assert IdentifyOptions.from_namespace(ns) == IdentifyOptions(
            "udpin:0.0.0.0:14540", ("z", "yaw"), tmp_path / "m.yaml", None, True, "px4")


class TestBodyVelocity:
    def test_that_enu_velocity_turns_into_the_heading_frame(self) -> None:
        # facing north (yaw +90 deg), flying north-west and up, turning left
        state = VehicleState(yaw_rad=math.pi / 2, velocity_enu_m_s=np.array([-0.5, 1.0, 0.2]),
                             body_rates_flu_rad_s=np.array([0.0, 0.0, 0.3]))
        assert body_velocity(state) == pytest.approx((1.0, 0.5, 0.2, 0.3))


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
class TestAgainstTheSimulator:
    async def test_that_identify_recovers_the_simulated_vehicle_close_to_table_1(self) -> None:
        # Real UDP on 127.0.0.1, the bundled pybullet simulator in real time (its MAVLink face as PX4).
        from gcs.sysid.fly import identify_vehicle
        from hil_sim.config.realism import RealismConfig
        from hil_sim.config.sim import SimConfig
        from hil_sim.server.server import SimServer

        # ideal: the simulator's flight stack is under test against Table 1; on `px4` the fit also takes
        # in EKF2's delay and noise (measured: x tau 0.32 s + dead time 0.34 s against 0.51 s)
        cfg = SimConfig(realism=RealismConfig(preset="ideal"))
        port = _free_udp_port()
        async with SimServer(cfg, listen=[f"udpout:127.0.0.1:{port}"], camera_port=None, speed=1.0) as srv:
            fits = await identify_vehicle(f"udpin:127.0.0.1:{port}", list(AXES), pre_s=1.0, hold_s=3.0, post_s=1.5)
            assert srv.autopilot is not None
        assert [f.axis for f in fits] == list(AXES)
        for f, tau_ref in zip(fits, ModelGains().tau_s, strict=True):
            assert f.k == pytest.approx(1.0, abs=0.15), f
            assert f.tau_s == pytest.approx(tau_ref, rel=0.35), f
            assert f.rms_residual < 0.05, f
        doc = yaml.safe_load(to_yaml_snippet(fits))
        assert len(ModelGains(**doc["mpc"]["model"]).tau_s) == 4

    async def test_that_a_pilot_takeover_in_the_simulator_ends_identify_without_a_command(self) -> None:
        # the simulator's scripted safety pilot takes over in POSCTL 5 s after OFFBOARD (the x step);
        # identify yields: the vehicle stays armed in POSCTL (no LAND, no mode, no re-arm from the GCS)
        from aerocommon.px4 import Px4Mode
        from gcs.sysid.fly import identify_vehicle
        from gcs.sysid.guard import FlightEnded
        from hil_sim.config.realism import RealismConfig
        from hil_sim.config.sim import SimConfig
        from hil_sim.server.server import SimServer

        realism = RealismConfig.model_validate({
            "preset": "ideal", "params": {"NAV_DLL_ACT": 1},  # the pilot model offers PX4's failsafe parameters
            "pilot": {"enabled": True, "rc_present": True,
                      "script": [{"on_event": "offboard", "after_s": 5.0, "action": "posctl"}]}})
        port = _free_udp_port()
        async with SimServer(SimConfig(realism=realism), listen=[f"udpout:127.0.0.1:{port}"], camera_port=None,
                             speed=1.0) as srv:
            with pytest.raises(FlightEnded) as info:
                await identify_vehicle(f"udpin:127.0.0.1:{port}", ["x", "y"], pre_s=1.0, hold_s=3.0, post_s=1.5)
            await asyncio.sleep(1.5)  # anything the GCS still sent would have acted by now
            assert srv.autopilot is not None
            commander = srv.autopilot.commander
            assert commander.mode is Px4Mode.POSCTL and commander.armed
        assert info.value.kind == "pilot_takeover"
        assert "Pilot took over" in str(info.value)
