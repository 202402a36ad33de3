"""Issue 11, item 4: the final descent near obstacles (gcs.planner.guidance), without flying.

The MPC is the real compiled one (cached); the geometry is the tight-space test missions'.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.mission.schema import Mission, load_mission
from gcs.mpc import TrajectoryMpc, costs, select_obstacles
from gcs.planner.build import mpc_config, mpc_obstacles
from gcs.planner.guidance import Guidance

DATA = Path(__file__).resolve().parent / "data" / "missions"


def _guidance(m: Mission) -> Guidance:
    return Guidance(m, TrajectoryMpc(mpc_config(m)), mpc_obstacles(m), m.payload.position_m)


def _repulsion_at(g: Guidance, x: float, y: float) -> float:
    cfg = g.mpc.config
    slots = select_obstacles(g.mpc_obstacles(), x, y, cfg.n_obstacles, cfg.body_radius_m)
    return float(costs.repulsion_cost(x, y, [o.as_tuple() for o in slots], cfg.repulsion))


@pytest.fixture(name="pillars", scope="module")
def fixture_pillars() -> Guidance:
    return _guidance(load_mission(DATA / "tight_two_pillars.yaml"))


class TestDescentNearObstacles:
    def test_that_the_payload_between_the_pillars_is_free_of_obstacle_cost_once_confirmed(self, pillars: Guidance) -> None:
        pillars._payload_xy = (3.0, 0.0)  # what approach_goal sets once the camera confirms it
        assert pillars.descent_blocked((3.0, 0.0, 0.04)) is None
        assert _repulsion_at(pillars, 3.0, 0.0) == 0.0
        # towards a pillar the cost still rises: 0.1 m from its ellipse (0.25 m inside the inflated one)
        assert _repulsion_at(pillars, 3.0, 0.75 - 0.3 - 0.1) > 1.0

    def test_that_without_a_confirmed_payload_the_full_inflation_applies(self, pillars: Guidance) -> None:
        pillars._payload_xy = None
        assert pillars.mpc_obstacles() is pillars.obstacles
        assert _repulsion_at(pillars, 3.0, 0.0) > 0.0  # 0.1 m from each inflated ellipse, inside the margin

    def test_that_a_payload_closer_to_an_obstacle_than_the_hull_radius_is_refused_with_the_numbers(
            self, pillars: Guidance) -> None:
        reason = pillars.descent_blocked((3.0, 0.75 - 0.3 - 0.2, 0.04))  # 0.2 m from pillar_left's ellipse
        assert reason is not None
        assert "pillar_left" in reason and "0.20 m from" in reason and "hull radius is 0.35 m" in reason
