"""Events the link reports about its peer (frozen value objects)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["LinkEvent", "PeerConnected", "LinkLost", "LinkRecovered"]


@dataclass(frozen=True, slots=True)
class PeerConnected:
    """The first HEARTBEAT from the peer arrived at ``t_s``."""

    t_s: float
    system_id: int
    component_id: int


@dataclass(frozen=True, slots=True)
class LinkLost:
    """No peer HEARTBEAT for ``timeout_s``; the last one arrived at ``last_heartbeat_t_s``."""

    t_s: float
    last_heartbeat_t_s: float
    timeout_s: float


@dataclass(frozen=True, slots=True)
class LinkRecovered:
    """A peer HEARTBEAT arrived at ``t_s`` after a loss that lasted ``outage_s``."""

    t_s: float
    outage_s: float


LinkEvent = PeerConnected | LinkLost | LinkRecovered
