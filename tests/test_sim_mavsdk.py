"""MAVSDK-Python 4.1 (a real third-party client) flies the bundled simulator over UDP.

The simulator runs in the test process (real Simulation, real sockets); the MAVSDK client runs in a
child process (this file run as a script), because MAVSDK's blocking C calls cannot be cancelled and
a crash must not take pytest down. The client prints one JSON line with what it saw; the test checks
it against the simulator's ground truth. MAVSDK needs real time, so these tests are short.
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
import sys
import time
from pathlib import Path

import pytest

CLIENT_TIMEOUT_S = 90.0


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _run_client(*args: str) -> dict:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, str(Path(__file__).resolve()), *args,
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
    )
    try:
        out, err = await asyncio.wait_for(proc.communicate(), CLIENT_TIMEOUT_S)
    except TimeoutError:
        proc.kill()
        await proc.wait()
        pytest.fail("MAVSDK client did not finish in time")
    lines = [ln for ln in out.decode().splitlines() if ln.startswith("{")]
    assert proc.returncode == 0 and lines, f"client rc={proc.returncode}\nstdout={out.decode()}\nstderr={err.decode()[-3000:]}"
    return json.loads(lines[-1])


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["ideal", "px4"])
async def test_that_mavsdk_flies_offboard_grabs_releases_lands_and_disarms(preset: str) -> None:
    from hil_sim.config.realism import RealismConfig
    from hil_sim.config.sim import SimConfig, VehicleParams
    from hil_sim.px4.autopilot import AutopilotConfig
    from hil_sim.server.server import SimServer

    port = _free_udp_port()
    ap = AutopilotConfig(params={"PD_GRIPPER_TO": 1.0})
    # heading 55.6 deg: body != world axes; px4: PX4 on a real vehicle (sim.realism, issue 12)
    cfg = SimConfig(vehicle=VehicleParams(start_yaw_rad=0.6), realism=RealismConfig(preset=preset))  # type: ignore[arg-type]
    async with SimServer(cfg, listen=[f"udpout:127.0.0.1:{port}"], camera_port=None, autopilot=ap) as srv:
        res = await _run_client("fly", f"udpin://0.0.0.0:{port}")
        truth = srv.sim.truth()
        grip = srv.sim.gripper
    assert res["autopilot_seen"], res
    assert res["position"]["lat"] == pytest.approx(49.6266, abs=1e-3)
    assert res["attitude_seen"] and res["armed_seen"] is not None
    assert res["flight_mode_initial"] == "HOLD"
    assert res["mode_in_offboard"] == "OFFBOARD"
    assert res["climb_m"] > 1.0  # body down = -1 m/s for 2.5 s
    # Forward in body frame at heading h (deg from north): displacement along (cos h, sin h) NED.
    assert res["heading_deg"] == pytest.approx(90.0 - math.degrees(0.6), abs=3.0)
    h = math.radians(res["heading_deg"])
    dn, de = res["forward_ned_m"]
    along = dn * math.cos(h) + de * math.sin(h)
    across = -dn * math.sin(h) + de * math.cos(h)
    assert along > 1.0 and abs(across) < 0.3 * along, res
    assert res["grab_ack"] == 0 and res["release_ack"] == 0  # MAV_RESULT_ACCEPTED, after IN_PROGRESS
    assert res["landed"] and res["disarmed"], res
    assert not truth.armed and truth.position_m[2] < 0.3
    assert not grip.close_commanded  # released last


@pytest.mark.slow
async def test_that_mavsdk_connects_on_px4_sitl_default_ports() -> None:
    from hil_sim.server.server import SimServer

    try:
        for port in (14580, 18570, 14540):
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.bind(("0.0.0.0", port))
    except OSError:
        pytest.skip("UDP 14580/18570/14540 busy (another simulator or PX4 SITL is running)")
    async with SimServer(camera_port=None) as srv:
        assert srv.udp_port(0) == 14580
        res = await _run_client("arm", "udpin://0.0.0.0:14540")
    assert res["autopilot_seen"] and res["armed_after_arm"] and not res["armed_after_disarm"], res


# ---- the client (runs in a child process) -----------------------------------------------------

async def _client_fly(url: str) -> dict:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
    from mavsdk.asyncio.plugins.offboard import OffboardAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.mavlink_direct import MavlinkMessage
    from mavsdk.plugins.offboard import VelocityBodyYawspeed

    res: dict = {"autopilot_seen": False}
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await m.add_any_connection(url)
    system = await m.first_autopilot(timeout_s=10)
    if system is None:
        return res
    res["autopilot_seen"] = True
    tel, action, off, direct = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system), MavlinkDirectAsync(system)

    async def first(gen_fn, timeout_s: float = 5.0):
        async def _get():
            async for item in gen_fn():
                return item
        return await asyncio.wait_for(_get(), timeout_s)

    pos = await first(tel.subscribe_position)
    res["position"] = {"lat": pos.latitude_deg, "lon": pos.longitude_deg, "rel_alt": pos.relative_altitude_m}
    att = await first(tel.subscribe_attitude_euler)
    res["attitude_seen"] = True
    res["armed_seen"] = await first(tel.subscribe_armed)
    res["flight_mode_initial"] = (await first(tel.subscribe_flight_mode)).name

    async def ned():
        pv = await first(tel.subscribe_position_velocity_ned)
        return pv.position.north_m, pv.position.east_m, pv.position.down_m

    await action.arm()
    p0 = await ned()
    await off.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, -1.0, 0.0))
    await off.start()
    await asyncio.sleep(2.5)
    res["mode_in_offboard"] = (await first(tel.subscribe_flight_mode)).name
    p1 = await ned()
    res["climb_m"] = p0[2] - p1[2]
    att = await first(tel.subscribe_attitude_euler)
    res["heading_deg"] = att.yaw_deg
    await off.set_velocity_body(VelocityBodyYawspeed(1.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(2.5)
    await off.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    p2 = await ned()
    res["forward_ned_m"] = (p2[0] - p1[0], p2[1] - p1[1])

    async def gripper(action_code: int) -> int:
        fields = {"target_system": 1, "target_component": 1, "command": 211, "confirmation": 0,
                  "param1": 1, "param2": action_code, "param3": 0, "param4": 0, "param5": 0, "param6": 0, "param7": 0}
        ack = await direct.send_command(MavlinkMessage("COMMAND_LONG", 0, 0, 1, 1, json.dumps(fields)))
        return int(json.loads(ack.fields_json)["result"])

    res["grab_ack"] = await gripper(1)
    res["release_ack"] = await gripper(0)
    await action.land()
    t0 = time.monotonic()
    res["landed"] = res["disarmed"] = False
    while time.monotonic() - t0 < 25.0:
        landed = (await first(tel.subscribe_landed_state)).name == "ON_GROUND"
        armed = await first(tel.subscribe_armed)
        res["landed"] = res["landed"] or landed
        if landed and not armed:
            res["disarmed"] = True
            break
        await asyncio.sleep(0.2)
    return res


async def _client_arm(url: str) -> dict:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await m.add_any_connection(url)
    system = await m.first_autopilot(timeout_s=10)
    res: dict = {"autopilot_seen": system is not None}
    if system is None:
        return res
    tel, action = TelemetryAsync(system), ActionAsync(system)

    async def armed_now() -> bool:
        async for a in tel.subscribe_armed():
            return bool(a)
        return False

    await action.arm()
    await asyncio.sleep(1.2)
    res["armed_after_arm"] = await armed_now()
    await action.disarm()
    await asyncio.sleep(1.2)
    res["armed_after_disarm"] = await armed_now()
    return res


def _client_main(argv: list[str]) -> int:
    import os

    mode, url = argv[0], argv[1]
    fn = {"fly": _client_fly, "arm": _client_arm}[mode]
    res = asyncio.run(asyncio.wait_for(fn(url), CLIENT_TIMEOUT_S - 10))
    print(json.dumps(res), flush=True)
    os._exit(0)  # MAVSDK's C threads may linger: end the process explicitly


if __name__ == "__main__":
    sys.exit(_client_main(sys.argv[1:]))
