"""aerograsp ground control: MAVLink link, vehicle proxy, MPC, force control, perception,
mission FSM, flight log and CLI."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("aerograsp")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
