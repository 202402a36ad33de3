"""Mission file loader: valid files load, each broken rule gives a located, readable error (exit 2)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.cli import main as cli_main
from gcs.composition import load_with_sim, sim_config, validate_main
from gcs.mission import MissionFileError, load_mission, parse_mission
from gcs.mission.geometry import ClearanceMeter, ellipse_distance, reachable

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "missions"
MISSIONS = sorted((ROOT / "missions").glob("*.yaml"))


class TestMissionSchema:
    @pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
    def test_that_every_shipped_mission_validates(self, path: Path) -> None:
        m, sim = load_with_sim(path)
        assert m.version == 1
        assert m.sim is not None and sim is not None
        assert m.grasp.nominal_force_n == 2.0

    def test_that_the_parking_garage_matches_the_paper(self) -> None:
        m, sim = load_with_sim(ROOT / "missions" / "parking_garage.yaml")
        assert sim is not None
        truth = sim.payload
        prior_error = math.dist(truth.position_m[:2], m.payload.position_m[:2])
        assert prior_error <= 0.5  # "known only to +-0.5 m"
        assert truth.mass_kg == pytest.approx(0.2)
        assert {o.name.split("_")[0] for o in m.obstacles} >= {"wall", "pillar", "pickup", "sedan"}
        # the payload lies between the pickup truck and a pillar
        truck = [o for o in m.obstacles if o.name.startswith("pickup")]
        pillar = min((o for o in m.obstacles if o.name.startswith("pillar")),
                     key=lambda o: math.dist(o.center_m, m.payload.position_m[:2]))
        d_truck = min(ellipse_distance(m.payload.position_m[:2], o.center_m, o.semi_axes_m) for o in truck)
        d_pillar = ellipse_distance(m.payload.position_m[:2], pillar.center_m, pillar.semi_axes_m)
        assert 0.35 < d_truck < 1.5 and 0.35 < d_pillar < 1.5

    @pytest.mark.parametrize(("name", "path", "rule"), [
        ("missing_field", "$.dropoff", "required field is missing"),
        ("wrong_type", "$.flight.cruise_speed_m_s", "must be a number"),
        ("unknown_key", "$.payload.colour", "unknown key"),
        ("obstacle_over_payload", "$.payload.position_m", "inside obstacle car"),
        ("negative_axis", "$.obstacles[3].semi_axes_m[0]", "must be > 0"),
        ("bad_version", "$.version", "unsupported version"),
        ("no_version", "$.version", "required field is missing"),
        ("bad_yaml", "$", "not valid YAML at line 3"),
        ("unreachable", "$.payload.position_m", "cannot be reached"),
    ])
    def test_that_a_broken_file_names_file_path_and_rule(self, name: str, path: str, rule: str) -> None:
        file = DATA / f"{name}.yaml"
        with pytest.raises(MissionFileError) as info:
            load_mission(file)
        err = info.value
        assert err.path == path
        assert rule in err.rule
        assert str(err).startswith(f"{file}: {path}: ")
        assert isinstance(err, ValueError)

    def test_that_the_bad_value_is_quoted(self) -> None:
        with pytest.raises(MissionFileError, match=r"must be > 0.0 \(got -1.0\)") as info:
            load_mission(DATA / "negative_axis.yaml")
        assert info.value.value == -1.0

    def test_that_version_is_checked_before_anything_else(self) -> None:
        # every other field is wrong too, but the version is what gets reported
        with pytest.raises(MissionFileError) as info:
            parse_mission({"version": 7, "nmae": 1, "home": "x"})
        assert info.value.path == "$.version"

    def test_that_a_missing_file_is_a_file_error(self, tmp_path: Path) -> None:
        with pytest.raises(MissionFileError, match="cannot read file"):
            load_mission(tmp_path / "nope.yaml")

    def test_that_start_inside_an_obstacle_is_refused(self) -> None:
        data = yaml.safe_load((DATA / "base.yaml").read_text())
        data["obstacles"].append({"name": "pillar", "center_m": [0.3, 0.2], "semi_axes_m": [0.2, 0.2]})
        with pytest.raises(MissionFileError, match="inside obstacle pillar") as info:
            parse_mission(data, "x.yaml")
        assert info.value.path == "$.home.position_m"

    def test_that_sim_start_must_match_home(self) -> None:
        data = yaml.safe_load((DATA / "base.yaml").read_text())
        data["sim"] = {"vehicle": {"start_position_m": [1.0, 0.0, 0.0]}}
        m = parse_mission(data, "x.yaml")  # the mission format itself leaves `sim:` to the simulator
        with pytest.raises(MissionFileError, match="must match") as info:
            sim_config(m, "x.yaml")
        assert info.value.path == "$.sim.vehicle.start_position_m"

    def test_that_a_sim_section_error_is_located_inside_sim(self) -> None:
        data = yaml.safe_load((DATA / "base.yaml").read_text())
        data["sim"] = {"payload": {"mass_kg": -0.2}}
        with pytest.raises(MissionFileError) as info:
            sim_config(parse_mission(data, "x.yaml"), "x.yaml")
        assert info.value.path == "$.sim.payload.mass_kg"
        assert str(info.value) == "x.yaml: $.sim.payload.mass_kg: must be > 0.0 (got -0.2)"

    @pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
    def test_that_the_standalone_simulator_builds_the_same_world(self, path: Path) -> None:
        from hil_sim.server.cli import load_sim_config  # reads the file's sim: (and camera:) without the GCS

        assert load_sim_config(path) == load_with_sim(path)[1]

    def test_that_validate_refuses_a_bad_sim_section(self, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
        data = yaml.safe_load((DATA / "base.yaml").read_text())
        data["sim"] = {"world": {"obstacles": "many"}}
        bad = tmp_path / "bad_sim.yaml"
        bad.write_text(yaml.safe_dump(data))
        assert cli_main(["validate", str(bad)]) == 2
        assert f"{bad}: $.sim.world.obstacles: " in capsys.readouterr().err

    def test_that_models_are_frozen(self) -> None:
        m = load_mission(DATA / "base.yaml")
        with pytest.raises(Exception, match="frozen"):
            m.flight.cruise_speed_m_s = 3.0  # type: ignore[misc]

    @settings(max_examples=25, deadline=None)
    @given(speed=st.floats(0.1, 3.0), alt=st.floats(1.0, 4.0), n=st.integers(0, 3),
           px=st.floats(3.0, 9.0))
    def test_that_missions_round_trip_through_yaml(self, speed: float, alt: float, n: int, px: float) -> None:
        data = yaml.safe_load((DATA / "base.yaml").read_text())
        data["flight"] = {"cruise_speed_m_s": speed, "cruise_altitude_m": alt}
        data["payload"]["position_m"][0] = px
        data["obstacles"] = [{"name": f"o{i}", "center_m": [2.0 * i, -4.0], "semi_axes_m": [0.5, 0.5]}
                             for i in range(n)]
        m = parse_mission(data)
        dumped = yaml.safe_dump(m.model_dump(mode="json"))
        assert parse_mission(yaml.safe_load(dumped)) == m


class TestMissionGeometry:
    def test_that_distance_to_a_circle_is_exact(self) -> None:
        assert ellipse_distance((3.0, 4.0), (0.0, 0.0), (1.0, 1.0)) == pytest.approx(4.0, abs=1e-3)
        assert ellipse_distance((0.5, 0.0), (0.0, 0.0), (1.0, 1.0)) == pytest.approx(-0.5, abs=1e-3)

    def test_that_the_clearance_meter_agrees_with_the_single_ellipse_distance(self) -> None:
        ellipses = [((0.0, 0.0), (1.0, 0.5)), ((4.0, 1.0), (0.5, 2.0)), ((-3.0, -2.0), (0.3, 0.3))]
        meter = ClearanceMeter(ellipses, samples=721)
        for p in [(2.0, 0.5), (0.2, 0.1), (-3.0, -1.0), (10.0, 10.0)]:
            want = min(ellipse_distance(p, c, ax) for c, ax in ellipses)
            assert meter.distance(p) == pytest.approx(want, abs=2e-3)
        assert ClearanceMeter([]).distance((0.0, 0.0)) == float("inf")

    def test_that_a_ring_with_a_gap_is_passable_and_without_is_not(self) -> None:
        ring = [((8.0, 2.0), (2.5, 0.5)), ((8.0, -2.0), (2.5, 0.5)), ((10.0, 0.0), (0.5, 2.5))]
        west_with_gap = [((6.0, 1.6), (0.5, 0.8)), ((6.0, -1.6), (0.5, 0.8))]
        assert reachable((0.0, 0.0), [(8.0, 0.0)], ring + west_with_gap, inflate_m=0.2) == [True]
        closed = ring + [((6.0, 0.0), (0.5, 2.5))]
        assert reachable((0.0, 0.0), [(8.0, 0.0)], closed, inflate_m=0.2) == [False]


class TestMissionValidateCommand:
    def test_that_validate_prints_a_summary_and_exits_0(self, capsys: pytest.CaptureFixture[str]) -> None:
        rc = validate_main(argparse.Namespace(mission=ROOT / "missions" / "parking_garage.yaml"))
        out = capsys.readouterr().out
        assert rc == 0
        assert "parking_garage" in out and "29 ellipses" in out and "0.28 m from the estimate" in out

    @pytest.mark.parametrize("name", ["missing_field", "wrong_type", "unknown_key", "obstacle_over_payload"])
    def test_that_the_cli_exits_2_on_a_broken_file(self, name: str, capsys: pytest.CaptureFixture[str]) -> None:
        rc = cli_main(["validate", str(DATA / f"{name}.yaml")])
        err = capsys.readouterr().err
        assert rc == 2
        assert f"{name}.yaml: $." in err

    def test_that_run_exits_2_on_a_broken_file_before_flying(self, capsys: pytest.CaptureFixture[str]) -> None:
        rc = cli_main(["run", str(DATA / "unknown_key.yaml"), "--no-plots"])
        assert rc == 2
        assert "unknown key" in capsys.readouterr().err
