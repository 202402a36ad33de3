"""The simulator as an asyncio server: Simulation + PX4-like Autopilot on MAVLink links + camera stream.

Wire contract
-------------
* MAVLink 2, aerograsp dialect (common.xml + jamming_gripper.xml), system 1 (``AutopilotConfig.system_id``),
  component 1.
* Default links, as PX4 SITL: UDP bound on **14580** sending to **127.0.0.1:14540** (offboard
  API: ``udpin://0.0.0.0:14540`` connects exactly as to PX4 SITL) and UDP bound on **18570**
  sending to **127.0.0.1:14550** (GCS, QGroundControl). Both also answer the latest sender, so
  ``udpout://127.0.0.1:14580`` works as well.
* ``listen=[URL, ...]`` replaces the defaults with ``aerocommon.transport.url`` forms: ``udpout:HOST:PORT``
  (send there from an ephemeral port, answer the sender), ``udpin:HOST:PORT`` (bind, answer whoever
  sends), ``tcpin:HOST:PORT`` (TCP server), ``tcp:HOST:PORT``, ``DEVICE:BAUD`` (a real serial port).
* ``serial_pty=True`` adds a pseudo-terminal carrying the same MAVLink, as a Pixhawk on USB
  (:attr:`SimServer.pty_device`, e.g. ``/dev/pts/5``; baud is irrelevant).
* Camera: ``hil_sim.server.camera_stream`` TCP server (default 127.0.0.1:5601); frames are rendered only
  while a client streams.
* Time: ``hil_sim.server.clock`` (real time x speed, or lockstep via UG_SIM_LOCKSTEP; the echo goes to
  every link). In lockstep the server sends an extra HEARTBEAT whenever a wall second passed
  without one (waiting for a grant, or slower than real time), for wall-clock link-loss detectors.
* Faults: ``hil_sim.server.faults`` on every link (vehicle-time loss/latency/outage; lockstep messages
  bypass them); the wire's size (``hil_sim.server.wire``, radio/usb/custom) before them, both ways.
* Signing: ``hil_sim.server.signing`` (PX4's MAV_SIGN_CFG) on every link's codec.

Inside: the vehicle is :func:`hil_sim.px4.vehicle.px4_simulation` (physics flown by PX4's flight stack),
its MAVLink face :class:`~hil_sim.px4.autopilot.Autopilot` (``autopilot=`` sets its identity, origin
and parameters); the links are :mod:`hil_sim.server.links`.

Embedding::

    async with SimServer(config, listen=["udpout:127.0.0.1:24540"], lockstep=True) as srv:
        print(srv.addresses)      # where it listens / sends
        await srv.wait_closed()   # or do other work; leaving the block stops it
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Sequence
from typing import Any

from aerocommon.transport.errors import LinkClosed
from hil_sim.config.sim import SimConfig
from hil_sim.px4.autopilot import Autopilot, AutopilotConfig
from hil_sim.px4.timesync import CompanionClock
from hil_sim.px4.vehicle import Px4Simulation, px4_simulation
from hil_sim.server.camera_stream import CameraStreamServer
from hil_sim.server.clock import SimClock
from hil_sim.server.faults import LinkFaults
from hil_sim.server.links import (
    DEFAULT_LINKS,
    LinkInfo,
    Outbox,
    encode_beside_wire,
    encode_for_links,
    forward,
    open_links,
    through_wire,
    uplink_due,
)
from hil_sim.server.signing import SimSigning
from hil_sim.server.truth import truth_snapshot
from mavlink_dialect import jamming_gripper as mav
from mavlink_dialect.codec import MAVLinkMessage

__all__ = ["DEFAULT_LINKS", "LinkInfo", "SimServer"]

log = logging.getLogger(__name__)
_AUTOPILOT_HZ = 100.0  # autopilot tick (commander + streams) rate, in vehicle time; the fastest stream is 100 Hz
_BATCH_STEPS = 50  # physics steps between yields to the event loop


class SimServer:
    """Run the simulator and serve it over MAVLink (see module docstring).

    Args:
        config: the mission's ``sim:`` section (default: an empty world).
        listen: link URLs replacing the PX4 SITL defaults.
        speed: real-time factor (``math.inf``: as fast as possible).
        lockstep: start in lockstep, waiting for the GCS's first UG_SIM_LOCKSTEP grant.
        serial_pty: also expose MAVLink on a pseudo-terminal.
        camera_port: TCP port of the camera stream (0: any free port, None: no camera stream).
        seed: seed for the simulation's noise and the link faults.
        autopilot: identity/origin/parameter overrides of the autopilot face.
    """

    def __init__(
        self,
        config: SimConfig | None = None,
        *,
        listen: Sequence[str] | str | None = None,
        speed: float = 1.0,
        lockstep: bool = False,
        serial_pty: bool = False,
        camera_port: int | None = 5601,
        seed: int = 0,
        autopilot: AutopilotConfig | None = None,
        unix_epoch_s: float | None = None,
        signing: SimSigning | None = None,
    ) -> None:
        self.signing = signing or SimSigning()  # MAV_SIGN_CFG-like policy of every link (hil_sim/server/signing.py)
        self.config = config or SimConfig()
        self._listen = [listen] if isinstance(listen, str) else list(listen or [])
        self.clock = SimClock(speed=speed, lockstep=lockstep)
        self._serial_pty = serial_pty
        self._camera_port = camera_port
        self._seed = seed
        self._ap_config = autopilot or AutopilotConfig(gripper=self.config.gripper_served_by)
        self._unix_epoch_s = unix_epoch_s
        self.links: list[LinkInfo] = []
        self.outbox = Outbox()  # a grant's last telemetry waits for its echo: one datagram (issue 16)
        self.pty_device: str | None = None
        self.camera: CameraStreamServer | None = None
        self.camera_frames = 0
        self.sim: Px4Simulation | None = None  # from start() to aclose()
        self.autopilot: Autopilot | None = None
        self.companion = CompanionClock(self.config.companion_clock)  # camera stamps, TIMESYNC tests
        self.faults: LinkFaults[MAVLinkMessage, tuple[LinkInfo, bytes]] = LinkFaults(self.config.faults, seed=seed + 7919)
        self.steps = 0
        self._tasks: list[asyncio.Task[None]] = []
        self._wake = asyncio.Event()
        self._closed = asyncio.Event()
        self._next_cam_t = 0.0
        self._stopping = False
        self.handler_errors = 0
        self._last_hb_wall = 0.0
        self._last_hb: MAVLinkMessage | None = None  # the last vehicle-time HEARTBEAT (repeated on the wall clock in lockstep)
        self._waiting = False  # lockstep: the loop waits for a grant
        self._wall_timer: asyncio.TimerHandle | None = None

    # ---- lifetime -----------------------------------------------------------------------------

    async def __aenter__(self) -> SimServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def start(self) -> None:
        """Build the simulation, open the links and the camera stream, start the loop."""
        # The EGL renderer plugin costs ~0.7 s to load: only when a camera stream can ask for frames.
        self.sim = px4_simulation(self.config, seed=self._seed, egl=None if self._camera_port is not None else False)
        epoch = time.time() if self._unix_epoch_s is None else self._unix_epoch_s
        self.autopilot = Autopilot(self.sim, self._ap_config, unix_epoch_s=epoch)
        try:
            self.links, self.pty_device = await open_links(
                self._listen, serial_pty=self._serial_pty, signing=self.signing, system_id=self._ap_config.system_id,
                link_cfg=self.config.realism.link)
            if self._camera_port is not None:
                self.camera = CameraStreamServer(port=self._camera_port)
                await self.camera.start()
        except BaseException:
            await self.aclose()
            raise
        for link in self.links:
            self._tasks.append(asyncio.create_task(self._reader(link), name=f"sim-rx-{link.name}"))
        self._tasks.append(asyncio.create_task(self._run(), name="sim-loop"))

    async def aclose(self) -> None:
        """Stop the loop, close links, the camera stream and the simulation (idempotent)."""
        self._stopping = True  # the loop also ends by itself should a cancellation get lost
        self._wake.set()
        if self._wall_timer is not None:
            self._wall_timer.cancel()
            self._wall_timer = None
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        self._tasks.clear()
        for link in self.links:
            with contextlib.suppress(Exception):
                await link.transport.aclose()
        self.links.clear()
        if self.camera is not None:
            with contextlib.suppress(Exception):
                await self.camera.aclose()
            self.camera = None
        if self.sim is not None:
            self.sim.close()
            self.sim = None
        self._closed.set()

    async def wait_closed(self) -> None:
        """Wait until :meth:`aclose` ran (e.g. serve until cancelled)."""
        await self._closed.wait()

    @property
    def simulation(self) -> Px4Simulation:
        """The running simulation (between :meth:`start` and :meth:`aclose`); RuntimeError otherwise."""
        if self.sim is None:
            msg = "SimServer: the simulation runs only between start() and aclose()"
            raise RuntimeError(msg)
        return self.sim

    @property
    def addresses(self) -> list[str]:
        """Human-readable list of where the server listens and sends."""
        out = []
        for link in self.links:
            local = link.local_address
            out.append(f"{link.name}" + (f" (bound {local[0]}:{local[1]})" if local else ""))
        if self.camera is not None:
            out.append(f"camera stream tcp 127.0.0.1:{self.camera.port}")
        return out

    def udp_port(self, index: int = 0) -> int:
        """The local port of the ``index``-th link (e.g. to learn an ephemeral port)."""
        addr = self.links[index].local_address
        if addr is None:
            msg = f"link {index} ({self.links[index].name}) has no local address"
            raise ValueError(msg)
        return addr[1]

    # ---- inbound ------------------------------------------------------------------------------

    async def _reader(self, link: LinkInfo) -> None:
        # Chunks are handled from the transport's IO callback (no loop turn between a grant's datagram
        # and the loop's wake-up, issue 16); this task handles what was queued before, and the close.
        link.transport.receive_with(lambda data: self._on_chunk(link, data))
        while True:
            try:
                data = await link.transport.recv()
            except LinkClosed:
                return
            self._on_chunk(link, data)

    def _on_chunk(self, link: LinkInfo, data: bytes) -> None:
        ap = self.autopilot
        if ap is None or self.sim is None:
            return
        # a datagram holds whole frames: a partial one is dropped and what follows its magic byte searched
        msgs = link.codec.feed(data, whole_frames=link.datagrams)
        self.signing.after_feed(link, ap.statustext)  # rejected frames: counted and said (STATUSTEXT)
        if len(self.links) > 1:
            forward(self.links, link, msgs, self._ap_config.system_id)
        for msg in msgs:
            if isinstance(msg, mav.MAVLink_setup_signing_message):
                self.signing.setup_signing(msg, link, self.links, self._ap_config.system_id, ap.statustext)
                continue
            if isinstance(msg, mav.MAVLink_ug_sim_lockstep_message):
                if msg.target_system in (0, self._ap_config.system_id):
                    self.clock.grant(int(msg.time_usec), self.sim.t_s, asyncio.get_running_loop().time())
                    self._wake.set()
                continue
            if link.wire_up is not None:
                link.wire_up.push(self.sim.t_s, msg, len(msg.get_msgbuf()))  # crosses the wire first
            else:
                self._deliver(msg)
        self._flush()

    def _deliver(self, msg: MAVLinkMessage) -> None:
        if self.faults.passthrough or self.sim is None:
            self._handle(msg)
        else:
            self.faults.uplink(self.sim.t_s, msg)

    def _handle(self, msg: MAVLinkMessage) -> None:
        """One inbound message into the autopilot; a bug there must not take the link down."""
        ap = self.autopilot
        if ap is None:
            return
        try:
            ap.handle(msg)
        except Exception:
            self.handler_errors += 1
            log.exception("simulator: error handling %s", msg.get_type())
            ap.statustext(f"Internal error handling {msg.get_type()}")

    # ---- outbound -----------------------------------------------------------------------------

    def _flush(self, tail: MAVLinkMessage | None = None, *, hold: bool = False) -> None:
        """Send what the autopilot produced (through the link faults), then ``tail`` (the lockstep echo,
        which no fault delays), packed into as few writes as possible; ``hold``: written later (`Outbox`)."""
        ap = self.autopilot
        if ap is None or self.sim is None:
            return
        out = ap.drain()
        t = self.sim.t_s
        for o in out:
            if o.msg.get_msgId() == 0 and getattr(o.msg, "_src_component", None) is None:  # the autopilot's
                self._last_hb_wall = time.monotonic()
                self._last_hb = o.msg
        pending = encode_for_links(self.links, out, t, ap.link_intervals_s, self.faults)
        for link in self.links:
            frames = through_wire(link, t, pending[id(link)])
            if tail is not None:
                frames.append(encode_beside_wire(link, t, tail))
            self.outbox.send(link, frames, hold=hold)

    # ---- the loop -----------------------------------------------------------------------------

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        sim, ap, clock = self.sim, self.autopilot, self.clock
        assert sim is not None and ap is not None  # start() built them before starting this task
        dt = sim.dt_s
        every = max(1, round(1.0 / (dt * _AUTOPILOT_HZ)))
        ap.tick()
        self._flush()
        while not self._stopping:
            target = clock.target_s(sim.t_s, loop.time())
            n = 0
            while sim.t_s + dt <= target + 1e-9 and not self._stopping:
                self.outbox.release()  # the held tick goes before anything of the next one
                for msg in uplink_due(self.links, sim.t_s):
                    self._deliver(msg)
                if not self.faults.passthrough:
                    for msg in self.faults.pop_uplink(sim.t_s):
                        self._handle(msg)
                sim.step()
                self.steps += 1
                if self.steps % every == 0:
                    ap.tick()
                    await self._camera_tick()
                    self._flush(hold=True)  # the echo may follow at once: then both in one write
                n += 1
                if n >= _BATCH_STEPS:
                    n = 0
                    self.outbox.release()
                    self._wall_heartbeat()
                    await asyncio.sleep(0)
                    target = clock.target_s(sim.t_s, loop.time())
            reached = clock.take_echo(sim.t_s, dt)
            # the echo goes last, in the same write as the telemetry before it (one datagram a tick)
            self._flush(None if reached is None else ap.mav.ug_sim_lockstep_encode(0, 0, reached, self.frames_sent))
            if clock.lockstep:
                self._wake.clear()
                if clock.reached(sim.t_s, dt):
                    # waiting for a grant: the wall timer keeps the wall-clock HEARTBEAT going (one
                    # re-arming timer instead of a time-out scheduled and cancelled every tick, issue 16)
                    self._waiting = True
                    if self._wall_timer is None:
                        self._wall_timer = loop.call_later(1.0, self._on_wall_timer)
                    try:
                        await self._wake.wait()
                    finally:
                        self._waiting = False
            elif clock.unthrottled:
                await asyncio.sleep(0)
            else:
                due = clock.wall_at(sim.t_s + dt)
                delay = 0.001 if due is None else max(0.001, due - loop.time())
                await asyncio.sleep(delay)

    def _on_wall_timer(self) -> None:
        """Lockstep, once a wall second while the loop waits for grants: the wall-clock HEARTBEAT."""
        self._wall_timer = None
        if self._stopping or not self.clock.lockstep:
            return
        if self._waiting:
            self._wall_heartbeat()
        self._wall_timer = asyncio.get_running_loop().call_later(1.0, self._on_wall_timer)

    def _wall_heartbeat(self) -> None:
        """Lockstep: a HEARTBEAT at least once per wall second (a GCS judges link loss on the wall clock,
        and lockstep may run slower than real time or wait for a grant). It repeats the last vehicle-time
        HEARTBEAT (never newer state: the run must not depend on machine speed); a dropped link stays silent."""
        if self.clock.lockstep and time.monotonic() - self._last_hb_wall >= 1.0:
            self._last_hb_wall = time.monotonic()
            msg = self._last_hb
            if msg is None or self.sim is None or self.faults.link_down(self.sim.t_s):
                return  # (no loss draw: the fault RNG must not depend on the wall clock)
            for link in self.links:
                link.transport.send(encode_beside_wire(link, self.sim.t_s, msg))

    async def _camera_tick(self) -> None:
        cam, sim = self.camera, self.sim
        if cam is None or sim is None or not cam.wants_frames():
            return
        t = sim.t_s
        if t + 1e-9 < self._next_cam_t:
            return
        self._next_cam_t = max(self._next_cam_t + 1.0 / self.config.camera.rate_hz, t)
        if self.faults.camera_frame_lost():
            return
        frame = sim.render_camera(t_us=self.companion.us(t))  # stamped by the companion's clock
        if self.clock.lockstep:
            if not await cam.send(frame):  # lockstep: never drop (the run must not depend on machine speed)
                return  # nobody took it: not in the echo's count
        else:
            cam.publish(frame)
        self.camera_frames += 1

    @property
    def frames_sent(self) -> int:  # the echo's count: frames a STOP withdrew froze runs (issue 27)
        return self.camera_frames - (self.camera.frames_withdrawn if self.camera is not None else 0)

    def truth(self) -> dict[str, Any]:  # for judging a run, never on the wire (issue 12 item 7)
        return truth_snapshot(self.sim, self.autopilot)

    @property
    def vehicle_time_s(self) -> float:
        return float(self.sim.t_s) if self.sim is not None else math.nan
