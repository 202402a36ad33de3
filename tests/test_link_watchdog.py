"""The flight's link watchdog: any message from the autopilot resets the silence."""

from __future__ import annotations

import pytest

from gcs.link.watchdog import LinkWatchdog


def test_that_telemetry_alone_keeps_the_link_alive_and_silence_over_the_limit_is_lost() -> None:
    w = LinkWatchdog(3.0, heard=0, t_s=10.0)
    heard = 0
    for k in range(1, 600):  # 6 s of 100 Hz telemetry (no heartbeat needed)
        heard += 1
        assert not w.update(heard, 10.0 + 0.01 * k)
    t = 10.0 + 0.01 * 599
    assert not w.update(heard, t + 2.99) and w.silent_s == pytest.approx(2.99)  # under the limit: not yet
    assert w.update(heard, t + 3.01) and w.silent_s == pytest.approx(3.01)
    assert not w.update(heard + 1, t + 3.02) and w.silent_s == 0.0  # heard again: alive
