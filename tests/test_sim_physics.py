"""Simulator physics: config, world, airframe/mixer, flight stack, load cell (real pybullet DIRECT)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from pydantic import ValidationError

from hil_sim.config.sim import (
    BoxObstacle,
    CylinderObstacle,
    LoadCellConfig,
    PhysicsConfig,
    SimConfig,
    VehicleParams,
    WindConfig,
    WorldConfig,
)
from hil_sim.physics.airframe import Airframe, Mixer, allocation_matrix
from hil_sim.physics.sensors import LoadCell
from hil_sim.px4.flight_stack import AttitudeSetpoint, TrajectorySetpoint
from hil_sim.px4.vehicle import Px4Simulation, px4_simulation

NAN = float("nan")
# The paper's Table 1 (identified closed-loop lags of the authors' simulated vehicle).
TABLE1_TAU_S = {"x": 0.51, "y": 0.51, "z": 0.40, "yaw": 0.54}


def tangent_tau(t: np.ndarray, y: np.ndarray, y_inf: float) -> float:
    """Eq. (7a): tau = 3/2 (t_63% - t_28%), t measured from the step."""
    yn = y / y_inf
    return 1.5 * (float(t[np.argmax(yn >= 0.632)]) - float(t[np.argmax(yn >= 0.283)]))


def take_off(sim: Px4Simulation, z_m: float = 2.0, settle_s: float = 5.0) -> None:
    sim.flight.arm()
    x, y, _ = sim.truth().position_m
    sim.flight.set_setpoint(TrajectorySetpoint.position((x, y, z_m), 0.0))
    sim.step_for(settle_s)


class TestSimConfig:
    def test_that_physics_rate_must_be_a_multiple_of_control_rate(self) -> None:
        with pytest.raises(ValidationError, match="multiple of control_hz"):
            PhysicsConfig(physics_hz=500, control_hz=300)

    def test_that_physics_below_500_hz_is_rejected(self) -> None:
        with pytest.raises(ValidationError, match="physics_hz"):
            PhysicsConfig(physics_hz=250, control_hz=250)

    def test_that_unknown_keys_are_rejected(self) -> None:
        with pytest.raises(ValidationError, match="extra"):
            SimConfig.model_validate({"vehicle": {"mass_kg": 1.5, "masss": 2}})

    def test_that_obstacles_parse_by_shape(self) -> None:
        cfg = SimConfig.model_validate(
            {"world": {"obstacles": [
                {"shape": "box", "position_m": [1, 2, 1], "size_m": [1, 2, 2]},
                {"shape": "cylinder", "position_m": [0, 3, 1], "radius_m": 0.3, "height_m": 2},
            ]}}
        )
        assert isinstance(cfg.world.obstacles[0], BoxObstacle)
        assert isinstance(cfg.world.obstacles[1], CylinderObstacle)

    def test_that_an_underpowered_vehicle_is_rejected(self) -> None:
        with pytest.raises(ValidationError, match="max thrust"):
            SimConfig(vehicle=VehicleParams(mass_kg=4.0))

    def test_that_the_thrust_to_weight_check_uses_the_configured_gravity(self) -> None:
        heavy = VehicleParams(mass_kg=2.8)  # 36.0 N max thrust: 1.2 x weight fits at 9.81, not at 11
        assert SimConfig(vehicle=heavy).vehicle.mass_kg == 2.8
        with pytest.raises(ValidationError, match="max thrust"):
            SimConfig(vehicle=heavy, physics=PhysicsConfig(gravity_m_s2=11.0))


class TestWorld:
    def test_that_the_world_is_built_from_boxes_and_cylinders(self) -> None:
        cfg = SimConfig(world=WorldConfig(obstacles=(
            BoxObstacle(name="wall", position_m=(5.0, 0.0, 1.5), size_m=(0.2, 4.0, 3.0), yaw_rad=0.0),
            CylinderObstacle(name="pillar", position_m=(-3.0, 2.0, 1.0), radius_m=0.25, height_m=2.0),
        )))
        with px4_simulation(cfg, egl=False) as sim:
            cid = sim.client_id
            names = [o.name for o in sim.world.obstacles]
            assert names == ["wall", "pillar"]
            lo, hi = p.getAABB(sim.world.obstacles[0].body_id, physicsClientId=cid)
            assert np.allclose(np.subtract(hi, lo), (0.2, 4.0, 3.0), atol=0.05)
            assert np.allclose(np.add(hi, lo) / 2.0, (5.0, 0.0, 1.5), atol=0.03)
            lo, hi = p.getAABB(sim.world.obstacles[1].body_id, physicsClientId=cid)
            assert np.allclose(np.subtract(hi, lo), (0.5, 0.5, 2.0), atol=0.05)
            # Payload: a dynamic cylinder standing on its bottom face; drop-off: visual only.
            pos, _ = sim.payload_pose()
            assert pos == pytest.approx((0.0, -2.5, 0.03), abs=1e-6)
            assert p.getDynamicsInfo(sim.world.payload_id, -1, physicsClientId=cid)[0] == pytest.approx(0.2)
            assert p.getCollisionShapeData(sim.world.dropoff_id, -1, physicsClientId=cid) == ()


class TestMixer:
    def test_that_the_mixer_reproduces_an_unsaturated_wrench(self) -> None:
        params = VehicleParams()
        rotor = Mixer(params).mix(18.0, (0.3, -0.2, 0.05))
        wrench = allocation_matrix(params) @ np.array(rotor)
        assert wrench == pytest.approx([18.0, 0.3, -0.2, 0.05], abs=1e-9)

    def test_that_saturation_sacrifices_yaw_before_roll(self) -> None:
        params = VehicleParams()
        mixer = Mixer(params)
        rotor = mixer.mix(30.0, (0.5, 0.0, 1.0))
        wrench = allocation_matrix(params) @ np.array(rotor)
        assert max(rotor) <= mixer.max_rotor_thrust_n + 1e-9
        assert wrench[1] == pytest.approx(0.5, abs=1e-6)
        assert abs(wrench[3]) < 1.0

    def test_that_motors_lag_with_the_up_time_constant(self) -> None:
        params = VehicleParams()
        dt = 0.0005
        af = Airframe(params, dt)
        w_target = 600.0
        af.command([params.k_thrust_n_s2 * w_target**2] * 6)
        for _ in range(round(params.motor_tau_up_s / dt)):
            af.step()
        assert af.rotor_speeds_rad_s[0] == pytest.approx(w_target * (1 - math.exp(-1)), rel=0.01)


class TestLoadCell:
    def test_that_the_load_cell_samples_at_its_rate_with_bias_and_noise_and_tares(self) -> None:
        lc = LoadCell(LoadCellConfig(rate_hz=100.0, noise_std_n=0.05, bias_n=0.4), np.random.default_rng(3))
        readings = []
        for k in range(2000):  # 2 s at 1 kHz
            if lc.update(k * 0.001, -1.0):
                readings.append(lc.reading_n)
        assert len(readings) == 200
        assert np.mean(readings) == pytest.approx(-0.6, abs=0.02)
        assert np.std(readings) == pytest.approx(0.05, rel=0.2)
        lc.tare()
        after = [lc.reading_n for k in range(2000, 3000) if lc.update(k * 0.001, -1.0)]
        assert np.mean(after) == pytest.approx(0.0, abs=0.03)


class TestFlightStack:
    @pytest.mark.parametrize(("physics_hz", "control_hz"), [(500, 250), (500, 100), (1000, 500)])
    def test_that_hover_holds_altitude(self, physics_hz: int, control_hz: int) -> None:
        cfg = SimConfig(physics=PhysicsConfig(physics_hz=physics_hz, control_hz=control_hz))
        with px4_simulation(cfg, seed=1, egl=False) as sim:
            take_off(sim, 2.0, 6.0)
            zs = []
            for _ in range(50):
                sim.step_for(0.1)
                zs.append(sim.truth().position_m[2])
            tr = sim.truth()
            assert max(abs(z - 2.0) for z in zs) < 0.05
            assert math.hypot(tr.position_m[0], tr.position_m[1]) < 0.05
            assert not tr.landed and not tr.on_ground

    @pytest.mark.slow
    def test_that_velocity_steps_are_first_order_like_table_1(self) -> None:
        with px4_simulation(SimConfig(), seed=1, egl=False) as sim:
            take_off(sim, 3.0, 5.0)
            for axis, name in enumerate(("x", "y", "z", "yaw")):
                sim.flight.set_setpoint(TrajectorySetpoint.velocity((0.0, 0.0, 0.0), yaw_rate_rad_s=0.0))
                sim.step_for(3.0)
                t0 = sim.t_s
                if name == "yaw":
                    sim.flight.set_setpoint(TrajectorySetpoint.velocity((0.0, 0.0, 0.0), yaw_rate_rad_s=1.0))
                else:
                    v = [0.0, 0.0, 0.0]
                    v[axis] = 1.0
                    sim.flight.set_setpoint(TrajectorySetpoint.velocity(tuple(v), yaw_rate_rad_s=0.0))
                ts, ys = [], []
                for _ in range(round(4.0 / sim.dt_s)):
                    sim.step()
                    tr = sim.truth()
                    ts.append(sim.t_s - t0)
                    ys.append(tr.rates_flu_rad_s[2] if name == "yaw" else tr.velocity_m_s[axis])
                y = np.array(ys)
                y_inf = float(np.mean(y[-250:]))
                k = y_inf / 1.0
                tau = tangent_tau(np.array(ts), y, y_inf)
                assert k == pytest.approx(1.0, abs=0.06), name
                assert tau == pytest.approx(TABLE1_TAU_S[name], rel=0.1), name
                assert max(ys) < 1.08 * y_inf, f"{name}: overshoot"
                if name == "z":
                    sim.flight.set_setpoint(TrajectorySetpoint.velocity((0.0, 0.0, -1.0), yaw_rate_rad_s=0.0))
                    sim.step_for(4.0)

    def test_that_hover_thrust_gives_zero_vertical_acceleration(self) -> None:
        with px4_simulation(SimConfig(), seed=1, egl=False) as sim:
            take_off(sim, 2.0, 5.0)
            level = (1.0, 0.0, 0.0, 0.0)
            sim.flight.set_setpoint(AttitudeSetpoint(level, sim.flight.hover_thrust))
            sim.step_for(0.3)
            v0 = sim.truth().velocity_m_s[2]
            sim.step_for(1.0)
            assert abs(sim.truth().velocity_m_s[2] - v0) < 0.05  # |a_z| < 0.05 m/s^2
            # 10 % more thrust: a_z = 0.1 g (less the climb drag).
            sim.flight.set_setpoint(AttitudeSetpoint(level, 1.1 * sim.flight.hover_thrust))
            sim.step_for(0.1)
            v1 = sim.truth().velocity_m_s[2]
            sim.step_for(0.5)
            assert (sim.truth().velocity_m_s[2] - v1) / 0.5 == pytest.approx(0.981, rel=0.12)

    def test_that_an_attitude_setpoint_is_tracked(self) -> None:
        with px4_simulation(SimConfig(), seed=1, egl=False) as sim:
            take_off(sim, 3.0, 5.0)
            roll = 0.2
            q = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
            sim.flight.set_setpoint(AttitudeSetpoint(q, sim.flight.hover_thrust / math.cos(roll)))
            sim.step_for(1.0)
            tr = sim.truth()
            w, x, y, z = tr.q_wxyz
            roll_now = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
            assert roll_now == pytest.approx(roll, abs=0.01)
            assert tr.velocity_m_s[1] < -0.5  # +roll (right wing down in FLU -> tilt to -y) accelerates -y

    def test_that_a_landing_is_detected_and_holds_still(self) -> None:
        with px4_simulation(SimConfig(), seed=1, egl=False) as sim:
            take_off(sim, 1.5, 4.0)
            sim.flight.set_setpoint(TrajectorySetpoint(position_m=(0.0, 0.0, NAN), velocity_m_s=(0.0, 0.0, -0.7)))
            t_touch = None
            while sim.t_s < 15.0 and not sim.flight.landed:
                sim.step_for(0.05)
                if t_touch is None and sim.truth().on_ground:
                    t_touch = sim.t_s
            assert t_touch is not None and sim.flight.landed
            assert sim.last_touchdown_speed_m_s == pytest.approx(0.7, abs=0.1)
            assert sim.t_s - t_touch < 3.0
            sim.flight.disarm()
            sim.step_for(1.0)
            tr = sim.truth()
            assert tr.on_ground and abs(tr.velocity_m_s[2]) < 0.01

    def test_that_an_empty_trajectory_setpoint_holds_zero_velocity_and_heading(self) -> None:
        with px4_simulation(SimConfig(), seed=1, egl=False) as sim:
            take_off(sim, 2.0, 4.0)
            sim.flight.set_setpoint(TrajectorySetpoint.velocity((1.0, 0.0, 0.0), yaw_rate_rad_s=0.5))
            sim.step_for(2.0)
            sim.flight.set_setpoint(TrajectorySetpoint())
            sim.step_for(3.0)
            tr = sim.truth()
            assert max(abs(v) for v in tr.velocity_m_s) < 0.05
            assert abs(tr.rates_flu_rad_s[2]) < 0.02

    def test_that_out_of_range_setpoints_are_refused(self) -> None:
        with pytest.raises(ValueError, match="thrust_norm"):
            AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), 1.5)
        with pytest.raises(ValueError, match="unit quaternion"):
            AttitudeSetpoint((0.0, 0.0, 0.0, 0.0), 0.5)
        with pytest.raises(ValueError, match="velocity_m_s"):
            TrajectorySetpoint.velocity((math.inf, 0.0, 0.0))


class TestCollisions:
    def test_that_flying_into_a_wall_counts_one_collision(self) -> None:
        wall = BoxObstacle(name="wall", position_m=(3.0, 0.0, 1.5), size_m=(0.2, 4.0, 3.0))
        with px4_simulation(SimConfig(world=WorldConfig(obstacles=(wall,))), seed=1, egl=False) as sim:
            take_off(sim, 1.5, 4.0)
            assert sim.collisions == 0
            assert sim.min_clearance_m == pytest.approx(3.0 - 0.1 - 0.315, abs=0.05)
            assert sim.clearance_m == pytest.approx(3.0 - 0.1 - 0.315, abs=0.05)
            sim.flight.set_setpoint(TrajectorySetpoint(position_m=(NAN, 0.0, 1.5), velocity_m_s=(1.0, NAN, NAN)))
            sim.step_for(4.0)
            assert sim.collisions == 1
            assert sim.min_clearance_m == pytest.approx(0.0, abs=0.01)
            sim.flight.set_setpoint(TrajectorySetpoint.position((0.0, 0.0, 1.5), 0.0))
            sim.step_for(5.0)
            assert sim.clearance_m > 2.0 and sim.min_clearance_m == pytest.approx(0.0, abs=0.01)
            assert sim.collisions == 1


class TestWind:
    def test_that_position_hold_rejects_a_steady_wind_and_drifts_downwind_when_level(self) -> None:
        cfg = SimConfig(wind=WindConfig(steady_m_s=(4.0, 0.0, 0.0)))
        with px4_simulation(cfg, seed=1, egl=False) as sim:
            take_off(sim, 2.0, 10.0)
            tr = sim.truth()
            assert math.hypot(tr.position_m[0], tr.position_m[1]) < 0.1
            # Leaning into the wind (positive pitch in FLU tilts the thrust towards -x... i.e. upwind).
            w, _x, y, _z = tr.q_wxyz
            assert 2.0 * (w * y) < -0.01
            sim.flight.set_setpoint(AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), sim.flight.hover_thrust))
            sim.step_for(2.0)
            assert sim.truth().velocity_m_s[0] > 0.3

    def test_that_gusts_are_deterministic_for_a_seed(self) -> None:
        cfg = SimConfig(wind=WindConfig(gust_std_m_s=1.5, gust_tau_s=0.5))
        runs = []
        for seed in (7, 7, 8):
            with px4_simulation(cfg, seed=seed, egl=False) as sim:
                take_off(sim, 2.0, 4.0)
                runs.append(sim.truth().position_m)
        assert runs[0] == runs[1]
        assert runs[0] != runs[2]


class TestCameraHook:
    def test_that_the_camera_renders_from_the_vehicle_pose_at_vehicle_time(self) -> None:
        from gcs.perception.config import CameraConfig

        spec = CameraConfig(width_px=64, height_px=48, renderer="tiny", rgb_noise_std=0.0, depth_noise_rel=0.0)
        with px4_simulation(SimConfig(camera=spec), seed=1, egl=False) as sim:
            take_off(sim, 1.0, 3.0)
            pos, r_wc = sim.camera_pose()
            body = np.array(sim.truth().position_m)
            assert np.linalg.norm(pos - body) == pytest.approx(np.linalg.norm(spec.mount_pos_body_m), abs=1e-6)
            frame = sim.render_camera()
            assert frame.t_us == round(sim.t_s * 1e6)
            assert frame.rgb.shape == (48, 64, 3)
            # Looking 30 deg down from 1 m: the ground fills the lower image at a plausible range.
            d = frame.depth_m[40:, :]
            assert np.all(d > 0.5) and np.all(d < 4.0)
