"""The simulator on the wire: asyncio links, rate limiter, faults, signing, clock, camera stream, truth."""
