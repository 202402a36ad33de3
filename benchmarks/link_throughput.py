"""Link throughput: UG_GRIPPER_STATUS messages/s through codec, memory link and UDP loopback.

Prints a table of messages/s and the ratio to the codec-only baseline measured in the
same run (the link's overhead over pymavlink's own encode+parse). The gripper status
runs at 100 Hz and telemetry at ~300 msg/s in total, so any rate in the thousands
leaves the control loop its time. Run: ``.venv/bin/python benchmarks/link_throughput.py``.
"""

from __future__ import annotations

import asyncio
import time

from gcs.link import MavConnection, UdpTransport, open_transport
from gcs.link.testing import MemoryLink
from mavlink_dialect.codec import MavCodec

N = 20_000
KEY = bytes(range(32))


def codec_only(signed: bool) -> float:
    tx = MavCodec(1, 1, signing_key=KEY if signed else None)
    rx = MavCodec(255, 190, signing_key=KEY if signed else None)
    t0 = time.perf_counter()
    got = 0
    for i in range(N):
        got += len(rx.feed(tx.encode(tx.mav.ug_gripper_status_encode(i, 1.0, 0.5, 0.0, 1, 0, 0))))
    assert got == N
    return N / (time.perf_counter() - t0)


async def through(kind: str, signed: bool) -> float:
    if kind == "memory":
        a, b = MemoryLink.pair()
    else:
        b = await open_transport("udpin:127.0.0.1:0")
        a = await UdpTransport.open(local=("127.0.0.1", 0), remote=b.local_address)
    key = KEY if signed else None
    async with MavConnection(a, system_id=1, component_id=1, heartbeat_rate_hz=None, signing_key=key) as tx, \
            MavConnection(b, heartbeat_rate_hz=None, signing_key=key) as rx:
        count = 0
        done = asyncio.Event()

        def on_msg(_m) -> None:
            nonlocal count
            count += 1
            if count >= N * 0.99:
                done.set()

        rx.add_listener(on_msg, "UG_GRIPPER_STATUS")
        t0 = time.perf_counter()
        for i in range(N):
            tx.send(tx.mav.ug_gripper_status_encode(i, 1.0, 0.5, 0.0, 1, 0, 0))
            if i % 50 == 49:
                # asyncio reads one datagram per loop iteration: a sender in the same loop
                # must yield often or the kernel buffer (~5000 small datagrams) overflows
                await asyncio.sleep(0)
        try:
            await asyncio.wait_for(done.wait(), 30)
        except TimeoutError:
            print(f"  {kind}: only {count} of {N} arrived")
        dt = time.perf_counter() - t0
        return count / dt


def main() -> None:
    rows = []
    for signed in (False, True):
        base = codec_only(signed)
        rows.append(("codec encode+parse", signed, base, 1.0))
        for kind in ("memory", "udp"):
            rate = asyncio.run(through(kind, signed))
            rows.append((f"MavConnection over {kind}", signed, rate, rate / base))
    print(f"{'path':28} {'signed':>6} {'msg/s':>10} {'vs codec':>9}")
    for name, signed, rate, ratio in rows:
        print(f"{name:28} {str(signed):>6} {rate:10.0f} {ratio:9.2f}")


if __name__ == "__main__":
    main()
