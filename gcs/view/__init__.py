"""Live view: watch a flight (and stop it) in the browser; replay a finished one on the same page.

`feed` is the sans-IO store a flight (or a replay) pushes into, `scene` the map's static layer,
`server` the aiohttp server (page, WebSocket feed, operator control), `live` the flight's side of
the view, `replay` the `aerograsp view LOG_DIR` command (typed `ViewOptions`).
"""

from gcs.view.feed import ViewFeed
from gcs.view.scene import scene_from_mission, solids_from_sim_section

__all__ = ["ViewFeed", "scene_from_mission", "solids_from_sim_section"]
