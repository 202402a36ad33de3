"""Obstacle selection, carrot chasing (44)-(47) and the parameter vector z of (5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.mpc import (
    Ellipse,
    MpcParams,
    carrot,
    distance_to_ellipse,
    pack_params,
    select_obstacles,
)
from gcs.mpc.obstacles import DUMMY_DISTANCE_M


def brute_distance(e: Ellipse, x: float, y: float) -> float:
    th = np.linspace(0.0, 2.0 * math.pi, 200001)
    bx, by = e.x_m + 0.5 * e.sx_m * np.cos(th), e.y_m + 0.5 * e.sy_m * np.sin(th)
    d = float(np.min(np.hypot(bx - x, by - y)))
    return -d if e.value(x, y) < 1.0 else d


class TestObstacles:
    def test_that_distance_to_a_circle_is_radial(self) -> None:
        c = Ellipse(1.0, -1.0, 2.0, 2.0)
        assert distance_to_ellipse(c, 4.0, 3.0) == pytest.approx(math.hypot(3, 4) - 1.0, abs=1e-9)
        assert distance_to_ellipse(c, 1.5, -1.0) == pytest.approx(-0.5, abs=1e-9)

    @pytest.mark.parametrize("pt", [(3.0, 0.2), (0.3, 0.1), (0.0, 3.0), (-0.2, -0.05), (2.5, 0.0), (0.4, 0.0), (0.0, 0.0)])
    def test_that_distance_to_an_ellipse_matches_a_dense_boundary_search(self, pt: tuple[float, float]) -> None:
        e = Ellipse(0.0, 0.0, 4.0, 1.0)
        assert distance_to_ellipse(e, *pt) == pytest.approx(brute_distance(e, *pt), abs=1e-5)
        tall = Ellipse(0.0, 0.0, 1.0, 4.0)
        assert distance_to_ellipse(tall, pt[1], pt[0]) == pytest.approx(brute_distance(tall, pt[1], pt[0]), abs=1e-5)

    @pytest.mark.parametrize("dy", [1e-11, 3e-10, 1e-6, 1e-3])
    def test_that_points_just_off_the_major_axis_inside_keep_their_accuracy(self, dy: float) -> None:
        # Ill-conditioned for the root of F(t): t sits next to the pole -b^2 (Newton climbs from there).
        e = Ellipse(0.0, 0.0, 18.0, 3.0)
        for x in (-0.3, 2.0, 7.0):
            assert distance_to_ellipse(e, x, dy) == pytest.approx(brute_distance(e, x, dy), abs=1e-6)

    def test_that_selection_ranks_by_distance_to_the_boundary_not_the_centre(self) -> None:
        wall = Ellipse(0.0, 5.0, 20.0, 1.0)  # centre 5 m away, boundary 4.5 m
        pillar = Ellipse(3.0, 0.0, 0.2, 0.2)  # centre 3 m away, boundary 2.9 m
        far_wall = Ellipse(0.0, 3.2, 40.0, 0.2)  # centre 3.2 m away, boundary 3.1 m
        near = Ellipse(-8.0, 0.0, 14.0, 1.0)  # centre 8 m away, boundary 1 m
        got = select_obstacles([wall, pillar, far_wall, near], 0.0, 0.0, 2)
        assert got == [near, pillar]

    def test_that_selection_inflates_by_the_body_radius_on_every_side(self) -> None:
        (o,) = select_obstacles([Ellipse(0.0, 2.0, 2.0, 1.0)], 0.0, 0.0, 1, body_radius_m=0.25)
        assert (o.sx_m, o.sy_m) == (2.5, 1.5)
        assert distance_to_ellipse(o, 0.0, 0.0) == pytest.approx(1.5 - 0.25)

    def test_that_missing_slots_are_padded_with_far_distinct_dummies(self) -> None:
        got = select_obstacles([Ellipse(1.0, 1.0, 1.0, 1.0)], 0.5, -0.5, 4)
        assert len(got) == 4
        assert got[0] == Ellipse(1.0, 1.0, 1.0, 1.0)
        for d in got[1:]:
            assert math.hypot(d.x_m - 0.5, d.y_m + 0.5) == pytest.approx(DUMMY_DISTANCE_M)
        assert len({(d.x_m, d.y_m) for d in got}) == 4

    def test_that_a_degenerate_ellipse_is_rejected_with_its_values(self) -> None:
        with pytest.raises(ValueError, match=r"sx_m=0.0"):
            Ellipse(0.0, 0.0, 0.0, 1.0)


class TestCarrot:
    def test_that_a_far_goal_is_clipped_to_w_max_with_full_speed(self) -> None:
        c = carrot([0.0, 0.0, 1.0], [10.0, 0.0, 1.0], w_max_m=1.3, v_max_m_s=0.5)
        assert c.p_ref_m == pytest.approx((1.3, 0.0, 1.0))
        assert (c.v0_m_s, c.v_n_m_s) == (0.5, 0.5)

    def test_that_a_near_goal_is_passed_with_a_slowing_profile(self) -> None:
        c = carrot([0.0, 0.0, 1.0], [0.3, 0.4, 1.0], w_max_m=1.0, v_max_m_s=0.5)
        assert c.p_ref_m == pytest.approx((0.3, 0.4, 1.0))
        assert c.v0_m_s == pytest.approx(0.5 * 0.5)  # alpha = |w| / w_max = 0.5 (47), (45)
        assert c.v_n_m_s == 0.0  # (46)

    def test_that_the_carrot_moves_along_the_line_to_the_goal_in_3d(self) -> None:
        c = carrot([2.0, 0.0, 2.0], [-1.5, 0.0, 0.0], w_max_m=1.3, v_max_m_s=0.5)
        w = np.subtract(c.p_ref_m, [2.0, 0.0, 2.0])
        assert np.linalg.norm(w) == pytest.approx(1.3)
        assert np.cross(w, [-3.5, 0.0, -2.0]) == pytest.approx(np.zeros(3), abs=1e-12)


class TestParams:
    def params(self, **kw: object) -> MpcParams:
        base: dict[str, object] = {
            "p_ref_m": (1.0, 2.0, 3.0), "yaw_ref_rad": 0.5, "v0_m_s": 0.2, "v_n_m_s": 0.0,
            "p_vis_m": (4.0, 5.0, 6.0), "c_lock": 1.0, "z_safe_m": 0.5,
            "obstacles": (Ellipse(7.0, 8.0, 1.0, 2.0), Ellipse(9.0, 10.0, 3.0, 4.0))}
        base.update(kw)
        return MpcParams(**base)  # type: ignore[arg-type]

    def test_that_z_follows_the_layout_of_eq_5(self) -> None:
        z = self.params().z_vector(2)
        assert z.tolist() == [1, 2, 3, 0.5, 0.2, 0.0, 4, 5, 6, 1.0, 0.5, 7, 8, 1, 2, 9, 10, 3, 4]
        assert len(z) == 11 + 4 * 2

    def test_that_packing_prepends_the_initial_state(self) -> None:
        p = pack_params(np.arange(8.0), self.params(), 2)
        assert p[:8].tolist() == list(range(8))
        assert len(p) == 8 + 11 + 4 * 2

    def test_that_a_wrong_obstacle_count_names_the_slots(self) -> None:
        with pytest.raises(ValueError, match="N_o = 3 slots but 2"):
            self.params().z_vector(3)

    def test_that_c_lock_outside_0_1_is_rejected(self) -> None:
        with pytest.raises(ValueError, match="c_lock"):
            self.params(c_lock=1.5).z_vector(2)

    def test_that_a_nan_state_is_rejected(self) -> None:
        with pytest.raises(ValueError, match="x0"):
            pack_params(np.array([0, 0, np.nan, 0, 0, 0, 0, 0.0]), self.params(), 2)
