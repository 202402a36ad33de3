"""The margin form of the obstacle cost (issue 11, item 4): zero beyond the margin, continuous at it."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from gcs.mpc import costs
from gcs.mpc.config import RepulsionWeights

W = RepulsionWeights(form="margin", margin_m=0.15, k_margin=20.0)
OBS = (1.0, -2.0, 1.3, 0.7)  # centre (1, -2), full axes 1.3 x 0.7 (semi-axes 0.65, 0.35)


def _cost_and_gradient() -> cs.Function:
    p = cs.SX.sym("p", 2)
    j = costs.repulsion_cost(p[0], p[1], [OBS], W)
    return cs.Function("j", [p], [j, cs.gradient(j, p)])


def _eval(fn: cs.Function, x: float, y: float) -> tuple[float, np.ndarray]:
    j, g = fn(cs.DM([x, y]))
    return float(j), np.asarray(g.full()).ravel()


class TestMarginRepulsion:
    def test_that_cost_and_gradient_are_exactly_zero_beyond_the_margin(self) -> None:
        fn = _cost_and_gradient()
        # just beyond the grown ellipse along both axes, on a diagonal, and far away
        for x, y in ((1.0 + 0.65 + 0.15 + 1e-6, -2.0), (1.0, -2.0 - 0.35 - 0.15 - 1e-6),
                     (1.0 + 0.6, -2.0 + 0.4), (30.0, 40.0)):
            j, g = _eval(fn, x, y)
            assert j == 0.0
            assert np.all(g == 0.0)

    def test_that_cost_and_gradient_are_continuous_at_the_margin(self) -> None:
        fn = _cost_and_gradient()
        edge = 1.0 + 0.65 + 0.15  # the grown ellipse's vertex on +x
        for eps in (1e-3, 1e-5, 1e-7):
            j_in, g_in = _eval(fn, edge - eps, -2.0)
            j_out, g_out = _eval(fn, edge + eps, -2.0)
            assert 0.0 < j_in < 1e3 * eps**2 + 1e-12  # quadratic onset: value ~ eps^2
            assert j_out == 0.0
            assert np.linalg.norm(g_in - g_out) < 1e3 * eps  # gradient -> 0 from inside, 0 outside

    def test_that_the_cost_on_the_minor_axis_vertex_is_k_margin_and_rises_inside(self) -> None:
        fn = _cost_and_gradient()
        j_vertex, g_vertex = _eval(fn, 1.0, -2.0 + 0.35)  # inflated ellipse's minor-axis vertex
        assert j_vertex == pytest.approx(20.0, rel=1e-12)
        assert g_vertex[1] < 0.0  # pushes out (+y) when minimised: the cost falls as y grows
        j_centre, _ = _eval(fn, 1.0, -2.0)
        assert j_centre > j_vertex

    def test_that_a_corridor_between_two_inflated_ellipses_is_free_of_cost_in_its_middle(self) -> None:
        # two pillars whose (inflated) ellipses leave a 0.4 m gap: the middle 0.1 m is outside both margins
        p = cs.SX.sym("p", 2)
        pillars = [(0.0, 0.0, 1.0, 1.0), (1.4, 0.0, 1.0, 1.0)]
        j = cs.Function("j", [p], [costs.repulsion_cost(p[0], p[1], pillars, W)])
        assert float(j(cs.DM([0.7, 0.0]))) == 0.0
        paper = RepulsionWeights(form="paper")
        jp = cs.Function("jp", [p], [costs.repulsion_cost(p[0], p[1], pillars, paper)])
        assert float(jp(cs.DM([0.7, 0.0]))) > 10.0  # the paper's form: a wall across the corridor

    def test_that_the_paper_form_is_still_available(self) -> None:
        paper = RepulsionWeights(form="paper")
        on_boundary = float(cs.DM(costs.repulsion_cost(1.0, 2.0, [(0.0, 2.0, 2.0, 1.0)], paper)))
        assert on_boundary == pytest.approx(10.0, rel=1e-9)
