"""Campaign units: --vary parsing and checking against a real mission, sampling, Wilson interval, store."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pytest

from gcs.campaign.args import CampaignOptions, add_arguments
from gcs.campaign.commands import campaign_main, plan_tasks
from gcs.campaign.report import parameter_axis, wilson_interval, write_report
from gcs.campaign.runner import RunResult
from gcs.campaign.sampling import sample_run
from gcs.campaign.spec import VaryError, apply_overrides, check_specs, parse_path, parse_vary
from gcs.campaign.store import CampaignStore
from gcs.composition import sim_config

MISSION = Path(__file__).parent / "data" / "missions" / "campaign_short.yaml"


def test_paths_and_distributions_parse() -> None:
    assert parse_path("sim.world.obstacles[2].size_m") == ("sim", "world", "obstacles", 2, "size_m")
    assert parse_path("sim.wind.steady_m_s[0]") == ("sim", "wind", "steady_m_s", 0)
    u = parse_vary("sim.wind.gust_std_m_s=uniform:0:1")
    assert (u.name, u.dist.kind, u.dist.args) == ("sim.wind.gust_std_m_s", "uniform", (0.0, 1.0))
    assert parse_vary("sim.load_cell.bias_n=normal:0:0.2").dist.args == (0.0, 0.2)
    assert parse_vary("grasp.nominal_force_n=choice:1.5,2,2.5").dist.args == (1.5, 2, 2.5)
    assert parse_vary("payload.color=choice:green,red").dist.args == ("green", "red")
    d = parse_vary("sim.payload.position_m=disk:0.5@payload.position_m").dist
    assert (d.kind, d.args, d.around) == ("disk", (0.5,), ("payload", "position_m"))
    assert parse_vary("sim.faults.uplink_loss=0.05").dist.args == (0.05,)
    assert parse_vary("sim.faults.uplink_loss=const:0.05").dist.args == (0.05,)


@pytest.mark.parametrize(("text", "words"), [
    ("sim.wind.gust_std_m_s=unifrom:0:1", ["unknown distribution 'unifrom'", "did you mean uniform"]),
    ("sim.wind.gust_std_m_s=uniform:1:0", ["LO <= HI"]),
    ("sim.wind.gust_std_m_s=uniform:0", ["uniform:LO:HI"]),
    ("sim.wind.gust_std_m_s=normal:0:x", ["STD must be a number", "'x'"]),
    ("sim.wind.gust_std_m_s", ["PATH=DIST"]),
    ("sim..wind=1", ["bad field path"]),
])
def test_malformed_specs_say_what_is_wrong(text: str, words: list[str]) -> None:
    with pytest.raises(VaryError) as err:
        parse_vary(text)
    for w in words:
        assert w in str(err.value)


def test_paths_are_checked_against_the_mission_and_the_sim_model() -> None:
    # present in the file, and absent from it but fields of the simulator's model (defaults)
    specs = [parse_vary(t) for t in ("sim.payload.position_m=disk:0.5@payload.position_m",
                                     "sim.wind.gust_std_m_s=uniform:0:2", "sim.load_cell.bias_n=uniform:-0.5:0.5",
                                     "sim.faults.uplink_latency_s=0.03", "sim.wind.steady_m_s[0]=normal:0:0.5",
                                     "grasp.nominal_force_n=choice:1.5,2.0")]
    data, effective = check_specs(MISSION, specs, sim_config)
    assert effective["sim"]["wind"]["gust_std_m_s"] == 0.0 and "wind" not in data["sim"]
    with pytest.raises(VaryError) as err:
        check_specs(MISSION, [parse_vary("sim.wind.gust_m_s=uniform:0:1")], sim_config)
    msg = str(err.value)
    assert str(MISSION) in msg and "sim.wind.gust_m_s" in msg and "did you mean 'gust_std_m_s'" in msg
    with pytest.raises(VaryError) as err:
        check_specs(MISSION, [parse_vary("sim.faults.uplink_loss=uniform:0:2")], sim_config)
    assert "$.sim.faults.uplink_loss" in str(err.value) and "2.0" in str(err.value)
    with pytest.raises(VaryError, match="index out of range"):
        check_specs(MISSION, [parse_vary("sim.world.obstacles[4].position_m=disk:1")], sim_config)
    with pytest.raises(VaryError, match="disk needs a 2-D or 3-D point"):
        check_specs(MISSION, [parse_vary("sim.payload.mass_kg=disk:1")], sim_config)


def test_overrides_create_absent_sections_and_copy_default_lists() -> None:
    specs = [parse_vary("sim.wind.steady_m_s[1]=1.5"), parse_vary("sim.faults.uplink_loss=0.05")]
    data, effective = check_specs(MISSION, specs, sim_config)
    out = apply_overrides(data, {"sim.wind.steady_m_s[1]": 1.5, "sim.faults.uplink_loss": 0.05}, effective)
    assert out["sim"]["wind"] == {"steady_m_s": [0.0, 1.5, 0.0]}
    assert out["sim"]["faults"] == {"uplink_loss": 0.05}
    assert "wind" not in data["sim"]  # the original mapping is untouched


def test_sampling_is_a_function_of_the_run_seed_alone() -> None:
    specs = [parse_vary("sim.payload.position_m=disk:0.5@payload.position_m"),
             parse_vary("sim.load_cell.bias_n=uniform:-0.5:0.5")]
    _, effective = check_specs(MISSION, specs, sim_config)
    a = sample_run(specs, effective, 7)
    assert a == sample_run(specs, effective, 7)
    assert a != sample_run(specs, effective, 8)
    # another --vary does not change what the others draw
    more = [*specs, parse_vary("sim.wind.gust_std_m_s=uniform:0:2")]
    _, eff2 = check_specs(MISSION, more, sim_config)
    assert {k: v for k, v in sample_run(more, eff2, 7).items() if k in a} == a
    cx, cy = effective["payload"]["position_m"][:2]
    for seed in range(200):
        p = sample_run(specs, effective, seed)
        x, y, z = p["sim.payload.position_m"]
        assert math.dist((x, y), (cx, cy)) <= 0.5 + 1e-6 and z == effective["sim"]["payload"]["position_m"][2]
        assert -0.5 <= p["sim.load_cell.bias_n"] <= 0.5


def test_a_planned_run_is_rebuilt_identically_by_a_campaign_starting_at_its_seed(tmp_path: Path) -> None:
    specs = [parse_vary("sim.load_cell.bias_n=uniform:-0.5:0.5")]
    data, effective = check_specs(MISSION, specs, sim_config)
    four = plan_tasks(data, effective, specs, 10, 4, tmp_path, set(), False, 60.0, sim_config)
    alone = plan_tasks(data, effective, specs, 12, 1, tmp_path, set(), False, 60.0, sim_config)
    assert [t.seed for t in four] == [10, 11, 12, 13]
    assert alone[0].seed == 12 and alone[0].params == four[2].params and alone[0].mission == four[2].mission
    assert [t.seed for t in plan_tasks(data, effective, specs, 10, 4, tmp_path, {11}, False, 60.0)] == [10, 12, 13]


def test_wilson_interval_matches_the_closed_form_values() -> None:
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == pytest.approx(1.0)
    lo, hi = wilson_interval(81, 100)
    assert lo == pytest.approx(0.7222, abs=1e-3) and hi == pytest.approx(0.8749, abs=1e-3)  # hand-computed, z = 1.96


def _result(seed: int, ok: bool, kind: str | None) -> RunResult:
    summary = {"success": ok, "abort_kind": kind, "aborted_reason": None if ok else "grasp failed twice",
               "payload_final_error_m": 0.05 if ok else None, "min_obstacle_clearance_m": 1.2,
               "contact_force_mean_n": 2.0, "contact_force_max_n": 3.1, "payload_mass_estimate_kg": 0.21,
               "mission_time_s": 70.0, "wall_time_s": 14.0}
    return RunResult(index=seed, seed=seed, params={"sim.load_cell.bias_n": 0.1 * seed},
                     exit_code=0 if ok else 1, summary=summary, wall_s=14.5, run_dir=f"/x/runs/seed_{seed}")


def test_store_keeps_rows_across_connections_and_the_report_names_failures(tmp_path: Path) -> None:
    store = CampaignStore(tmp_path / "campaign.sqlite")
    store.set_meta({"seed": 0, "specs": ["sim.load_cell.bias_n=uniform:-0.5:0.5"], "runs": 3, "true_mass_kg": 0.2})
    for r in (_result(0, True, None), _result(1, False, "grasp_failed"), _result(2, True, None)):
        store.add(r)
    store.close()
    again = CampaignStore(tmp_path / "campaign.sqlite")
    assert again.finished_seeds() == {0, 1, 2}
    runs = again.runs()
    assert [r["success"] for r in runs] == [1, 0, 1] and runs[1]["abort_kind"] == "grasp_failed"
    assert runs[0]["params"] == {"sim.load_cell.bias_n": 0.0} and runs[0]["summary"]["mission_time_s"] == 70.0
    report = write_report(tmp_path, runs, again.meta()).read_text()
    assert "2/3" in report and "Wilson" in report
    assert "grasp_failed: 1 run(s), seeds 1" in report and "aerograsp run /x/runs/seed_1/mission.yaml --seed 1" in report
    assert (tmp_path / "report" / "success.png").stat().st_size > 0
    assert (tmp_path / "report" / "param_0_sim_load_cell_bias_n.png").stat().st_size > 0
    assert parameter_axis([3.0, 4.0, 0.0], [0.0, 0.0, 0.0]) == 5.0 and parameter_axis("red", None) == "red"


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(argv)


def test_a_bad_vary_path_is_exit_2_before_anything_flies(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    code = campaign_main(_args(str(MISSION), "--runs", "3", "--out", str(out),
                               "--vary", "sim.load_cell.bias=uniform:-0.5:0.5"), sim_config)
    err = capsys.readouterr().err
    assert code == 2
    assert str(MISSION) in err and "sim.load_cell.bias" in err and "uniform:-0.5:0.5" in err
    assert "did you mean 'bias_n'" in err
    assert not out.exists()
    code = campaign_main(_args(str(MISSION), "--runs", "3", "--out", str(out),
                               "--vary", "sim.load_cell.noise_std_n=normal:0:0.05"), sim_config)
    err = capsys.readouterr().err
    assert code == 2 and "$.sim.load_cell.noise_std_n: must be >= 0" in err and "run seed" in err
    assert not out.exists()


def test_the_campaign_options_are_the_parsed_command_line(tmp_path: Path) -> None:
    ns = _args(str(MISSION), "--runs", "4", "--out", str(tmp_path), "--vary", "a.b=1", "--vary", "c=uniform:0:1",
               "--seed", "9", "--workers", "2", "--engine", "ray", "--address", "auto", "--resume", "--keep-logs",
               "--run-timeout", "60")
    assert CampaignOptions.from_namespace(ns) == CampaignOptions(
        MISSION, 4, tmp_path, ("a.b=1", "c=uniform:0:1"), 9, 2, "ray", "auto", True, True, 60.0)
    defaults = CampaignOptions.from_namespace(_args(str(MISSION), "--runs", "1", "--out", str(tmp_path)))
    assert defaults == CampaignOptions(MISSION, 1, tmp_path)


def test_a_disk_draw_keeps_the_fields_own_z_and_stays_within_its_radius() -> None:
    spec = parse_vary("sim.payload.position_m=disk:0.5@payload.position_m")
    effective = {"payload": {"position_m": [1, 2, 7]}, "sim": {"payload": {"position_m": [0.0, 0.0, 0]}}}
    for seed in range(20):
        x, y, z = sample_run([spec], effective, seed)["sim.payload.position_m"]
        assert math.hypot(x - 1, y - 2) <= 0.5 and z == 0 and isinstance(z, int)
    assert sample_run([spec], effective, 3) == sample_run([spec], effective, 3)  # a function of the seed alone
