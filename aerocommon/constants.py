"""Constants that the GCS and the simulator both use, written once.

- `STANDARD_GRAVITY_M_S2`: the standard acceleration of gravity (CGPM 1901, 9.80665 m/s^2), which PX4
  also uses (`CONSTANTS_ONE_G`). The simulator's world gravity is a setting of its own
  (`sim.physics.gravity_m_s2`, default 9.81) and is read from there, not from here.
- `EARTH_RADIUS_M`: the sphere PX4's local map projection uses (`CONSTANTS_RADIUS_OF_EARTH` in
  `lib/geo/geo.h`, 6 371 000 m), so a geodetic mission frame and the simulator's GPS agree with PX4.
- `ExitCode`: the process exit codes of every `aerograsp` command (DESIGN.md's CLI contract).
- `CAMERA_SPEC_PATTERN`: the grammar of a camera source, `sim | none | realsense[:SERIAL] | replay:DIR`.
- `BUNDLED_SIMULATOR_UID2`: AUTOPILOT_VERSION.uid2 of the bundled simulator's autopilot (the ASCII text
  ``aerograsp-sim``, zero-padded to the field's 18 bytes). A real autopilot puts its hardware UID there
  or zeros; `aerograsp identify` flies a loopback link without `--yes-it-flies` only when it reads this.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["BUNDLED_SIMULATOR_UID2", "CAMERA_SPEC_HELP", "CAMERA_SPEC_PATTERN", "EARTH_RADIUS_M", "STANDARD_GRAVITY_M_S2",
           "ExitCode"]

STANDARD_GRAVITY_M_S2 = 9.80665
EARTH_RADIUS_M = 6_371_000.0


class ExitCode(IntEnum):
    """What an `aerograsp` command returns to the shell."""

    OK = 0            # the mission (or command) succeeded
    FAILED = 1        # the mission failed or aborted safely; a replay that differs
    BAD_INPUT = 2     # usage, a mission file, a URL, a missing tool
    LINK = 3          # the link could not be opened or died


CAMERA_SPEC_PATTERN = r"^(sim|none|realsense(:[A-Za-z0-9_-]+)?|replay:.+)$"
CAMERA_SPEC_HELP = "sim, none, realsense[:SERIAL] or replay:DIR"

BUNDLED_SIMULATOR_UID2: tuple[int, ...] = tuple(b"aerograsp-sim".ljust(18, b"\0"))
