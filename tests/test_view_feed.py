"""Live view (issue 17): the sans-IO feed, the scene, the replay loader (no browser, no sockets)."""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path

import numpy as np
import pytest

from gcs.flightlog.signals import COLUMNS, SignalWriter
from gcs.mission.schema import load_mission
from gcs.view.feed import SAMPLE_KEYS, ViewCursor, ViewFeed, json_safe
from gcs.view.replay import load_log, replay_rows
from gcs.view.scene import scene_from_mission, solids_from_sim_section

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "missions" / "e2e_short.yaml"


def _row(t: float, phase: str = "approach", **kw: object) -> dict[str, object]:
    return {"t_s": t, "phase": phase, "zeta": 0, "x_m": t, "y_m": -t, "z_m": 1.0, "f_m_n": math.nan, **kw}


class TestViewFeed:
    def test_that_rows_are_decimated_to_the_history_rate_in_vehicle_time(self) -> None:
        feed = ViewFeed(history_hz=20.0)
        for k in range(1000):  # 10 s at 100 Hz
            feed.push_row(_row(k * 0.01))
        assert feed.rows_seen == 1000
        assert len(feed.samples) == 200
        t = np.array([s[1 + SAMPLE_KEYS.index("t_s")] for s in feed.samples])
        assert np.allclose(np.diff(t), 0.05, atol=1e-9)

    def test_that_the_ring_buffer_stays_bounded(self) -> None:
        feed = ViewFeed(history_hz=100.0, max_samples=50)
        for k in range(500):
            feed.push_row(_row(k * 0.01))
        assert len(feed.samples) == 50
        assert feed.samples[-1][0] == 500

    def test_that_a_phase_change_is_an_event_with_the_abort_reason_and_a_sample(self) -> None:
        feed = ViewFeed(history_hz=1.0)
        feed.push_row(_row(0.0, "approach"))
        feed.push_row(_row(0.01, "approach"))
        feed.push_row(_row(0.02, "abort_land"), reason="operator abort (view)")
        assert [e["phase"] for e in feed.events] == ["approach", "abort_land"]
        assert feed.events[1] == {"t_s": 0.02, "phase": "abort_land", "from": "approach", "reason": "operator abort (view)"}
        assert len(feed.samples) == 2  # the transition is sampled although the 1 Hz slot was not due

    def test_that_a_snapshot_returns_only_what_the_reader_has_not_seen(self) -> None:
        feed = ViewFeed(history_hz=10.0)
        cur = ViewCursor()
        for k in range(10):
            feed.push_row(_row(k * 0.1))
        first = feed.snapshot(cur)
        assert len(first["samples"]) == 10 and len(first["events"]) == 1
        assert feed.snapshot(cur)["samples"] == [] and feed.snapshot(cur)["events"] == []
        feed.push_row(_row(1.0))
        assert [s[0] for s in feed.snapshot(cur)["samples"]] == [11]

    def test_that_snapshots_are_strict_json_without_nan(self) -> None:
        feed = ViewFeed()
        feed.push_row(_row(0.0, f_m_n=math.inf, beta=np.float64(0.5)))
        feed.push_mpc(0.0, np.array([[0.0, 1.0, 2.0, 0.3], [math.nan, 1.0, 2.0, 0.3]]))
        text = json.dumps(feed.snapshot(ViewCursor()), allow_nan=False)
        snap = json.loads(text)
        assert snap["state"]["f_m_n"] is None and snap["state"]["beta"] == 0.5
        assert snap["mpc"]["X"] == [[0.0, 1.0, 2.0], [None, 1.0, 2.0]]

    def test_that_a_frame_is_handed_to_each_reader_once(self) -> None:
        feed = ViewFeed()
        a, b = ViewCursor(), ViewCursor()
        rgb = np.zeros((4, 6, 3), dtype=np.uint8)
        feed.push_frame(1.0, 7, rgb, [{"u_px": 2.0, "v_px": 1.0, "accepted": True}])
        fa = feed.new_frame(a)
        assert fa is not None and fa.rgb is rgb and fa.detections[0]["accepted"]
        assert feed.new_frame(a) is None
        assert feed.new_frame(b) is fa

    def test_that_json_safe_maps_numpy_and_non_finite_values(self) -> None:
        assert json_safe({"a": np.float32(1.5), "b": [math.nan, 2], "c": (True, None)}) == {"a": 1.5, "b": [None, 2], "c": [True, None]}


class TestFeedEvents:
    """The event log's records (gcs.flight.event_log) in the feed: the autopilot's words, modes, acks."""

    TEXT = {"t_s": 1234.5, "wall_s": 1.7e9, "kind": "statustext", "severity": "CRITICAL",
            "text": "Arming denied: vehicle not landed", "system_id": 1, "component_id": 1, "complete": True}
    MODE = {"t_s": 1235.0, "wall_s": 1.7e9, "kind": "mode", "mode": "AUTO_LOITER", "previous": "OFFBOARD",
            "by": "ground_station_takeover", "cause": "foreign_command", "reason": "accepted SET_MODE from 255"}
    DENIED = {"t_s": 1235.1, "wall_s": 1.7e9, "kind": "command", "command": "MAV_CMD_COMPONENT_ARM_DISARM",
              "result": "MAV_RESULT_TEMPORARILY_REJECTED", "reason": "Arming denied: vehicle not landed"}

    def test_that_each_record_reaches_a_reader_once_at_the_newest_rows_vehicle_time(self) -> None:
        feed = ViewFeed()
        cur, late = ViewCursor(), ViewCursor()
        feed.push_event(self.TEXT)  # before the first row: no vehicle time yet
        feed.push_row(_row(2.0, "takeoff"))
        first = feed.snapshot(cur)["events"]
        assert first[0] == {k: v for k, v in self.TEXT.items() if k != "wall_s"} | {"t_s": None}
        assert first[1]["phase"] == "takeoff" and "kind" not in first[1]
        feed.push_row(_row(2.5, "takeoff"))
        feed.push_event(self.MODE)
        feed.push_event(self.DENIED)
        second = feed.snapshot(cur)["events"]
        assert [(e["kind"], e["t_s"]) for e in second] == [("mode", 2.5), ("command", 2.5)]
        assert second[0]["by"] == "ground_station_takeover" and second[1]["reason"] == self.DENIED["reason"]
        assert feed.snapshot(cur)["events"] == []  # once per reader
        assert [e.get("kind") for e in feed.snapshot(late)["events"]] == ["statustext", None, "mode", "command"]
        json.dumps(feed.snapshot(ViewCursor()), allow_nan=False)

    def test_that_phase_abort_and_unknown_records_are_left_to_the_rows_and_the_outcome(self) -> None:
        feed = ViewFeed()
        feed.push_row(_row(0.0, "approach"))
        for kind in ("phase", "abort", "forward", None):
            feed.push_event({"t_s": 1.0, "kind": kind, "name": "approach"})
        feed.push_event({"t_s": 1.0, "kind": "foreign", "what": "SET_MODE from system 255 component 190"}, t_s=0.7)
        assert [(e.get("kind"), e["t_s"]) for e in feed.events] == [(None, 0.0), ("foreign", 0.7)]

    def test_that_the_records_kept_are_bounded_but_phases_still_come(self) -> None:
        feed = ViewFeed(max_log_events=3)
        for k in range(10):
            feed.push_event({**self.TEXT, "text": f"t{k}"})
        feed.push_row(_row(0.0, "approach"))
        assert [e.get("text") for e in feed.events] == ["t0", "t1", "t2", None]
        assert feed.log_events_dropped == 7

    def test_that_the_flights_event_log_feeds_the_live_view(self) -> None:
        from gcs.flight.event_log import EventLog
        from gcs.view.live import LiveView

        view = LiveView(load_mission(SHORT), "127.0.0.1:0", None)  # not started: no socket
        log = EventLog(None, clock=lambda: 99.0)
        log.listeners.append(view.event)  # what Flight.attach_view does
        view.row(_row(3.0, "descend"))
        log.write("statustext", severity="WARNING", text="Offboard lost", system_id=1, component_id=1, complete=True)
        log.write("phase", name="descend")
        events = view.feed.snapshot(ViewCursor())["events"]
        assert [(e.get("kind"), e["t_s"]) for e in events] == [(None, 3.0), ("statustext", 3.0)]
        assert events[1]["severity"] == "WARNING" and events[1]["text"] == "Offboard lost"


class TestScene:
    def test_that_the_scene_holds_the_mission_obstacles_prior_and_dropoff(self) -> None:
        m = load_mission(SHORT)
        s = scene_from_mission(m, solids=None)
        assert s["obstacles"] == [{"name": "crate", "x": 1.5, "y": -2.5, "a": 0.6, "b": 0.4}]
        assert s["payload"]["uncertainty_m"] == 0.5 and s["payload"]["x"] == 2.8
        assert s["dropoff"] == {"x": -1.0, "y": 2.0, "r": 0.5}
        x0, y0, x1, y1 = s["bounds"]
        assert x0 < -1.0 < 2.8 < x1 and y0 < -2.9 and y1 > 2.0
        json.dumps(s, allow_nan=False)

    def test_that_solids_are_read_from_the_raw_sim_section(self) -> None:
        sim = {"world": {"obstacles": [
            {"shape": "box", "name": "crate", "position_m": [1.5, -2.5, 0.5], "size_m": [1.0, 0.6, 1.0]},
            {"shape": "cylinder", "name": "p", "position_m": [0, 0, 1.0], "radius_m": 0.25, "height_m": 2.0,
             "color_rgba": [1, 0, 0, 1]},
            {"shape": "box", "name": "broken"}]}}
        solids = solids_from_sim_section(sim)
        assert [s["name"] for s in solids] == ["crate", "p"]
        assert solids[0]["sx"] == 1.0 and solids[0]["z_top"] == 1.0
        assert solids[1]["r"] == 0.25 and solids[1]["color"] == "#ff0000"
        assert solids_from_sim_section(None) == []


class TestReplay:
    def _log(self, tmp_path: Path) -> Path:
        (tmp_path / "mission.yaml").write_text(SHORT.read_text())
        with SignalWriter(tmp_path / "signals.csv") as w:
            for k in range(300):
                phase = "approach" if k < 200 else "abort_land"
                w.write({"t_s": 0.01 * k, "phase": phase, "x_m": 0.01 * k, "y_m": 0.0, "z_m": 1.0})
        (tmp_path / "summary.json").write_text(json.dumps({"aborted_reason": "operator abort (view)",
                                                           "success": False, "mission_time_s": 3.0}))
        return tmp_path

    def test_that_a_log_replays_every_row_and_ends_with_the_outcome(self, tmp_path: Path) -> None:
        data = load_log(self._log(tmp_path))
        assert len(data.rows) == 300 and set(data.rows[0]) == set(COLUMNS)
        assert [s["name"] for s in data.scene["solids"]] == ["crate"] and data.scene["live"] is False
        feed = ViewFeed(scene=data.scene)
        clock = iter(np.arange(0.0, 100.0, 0.5))
        asyncio.run(replay_rows(feed, data, speed=2.0, clock=lambda: float(next(clock)), tick_s=0.0))
        assert feed.rows_seen == 300 and feed.done
        assert feed.events[1]["phase"] == "abort_land" and feed.events[1]["reason"] == "operator abort (view)"
        assert feed.events[-1]["phase"] == "end" and feed.events[-1]["success"] is False

    def test_that_the_event_log_is_replayed_on_the_tables_vehicle_time(self, tmp_path: Path) -> None:
        log_dir = self._log(tmp_path)
        lines = [  # the event log's clock runs 100 s ahead of vehicle time (no lockstep)
            {"t_s": 99.9, "kind": "mode", "mode": "AUTO_LOITER", "previous": None, "by": None},
            {"t_s": 100.0, "kind": "phase", "name": "approach"},
            {"t_s": 101.0, "kind": "statustext", "severity": "WARNING", "text": "Wind too strong", "complete": True},
            {"t_s": 102.5, "kind": "phase", "name": "abort_land"},
            {"t_s": 102.6, "kind": "command", "command": "MAV_CMD_NAV_LAND", "result": "MAV_RESULT_DENIED",
             "reason": "Landing denied"},
            {"t_s": 109.0, "kind": "statustext", "severity": "INFO", "text": "Disarmed", "complete": True},
        ]
        text = "\n".join(json.dumps(x) for x in lines[:3]) + "\nnot json\n" + "\n".join(json.dumps(x) for x in lines[3:])
        (log_dir / "events.jsonl").write_text(text + "\n")
        data = load_log(log_dir)
        assert [(round(t, 6), r["kind"]) for t, r in data.events] == [
            (-0.1, "mode"), (0.0, "phase"), (1.0, "statustext"), (2.5, "phase"), (2.6, "command"), (9.0, "statustext")]
        feed = ViewFeed(scene=data.scene)
        clock = iter(np.arange(0.0, 100.0, 0.25))
        asyncio.run(replay_rows(feed, data, speed=1.0, clock=lambda: float(next(clock)), tick_s=0.0))
        seen = [(e.get("kind") or e["phase"], round(e["t_s"], 6)) for e in feed.events]
        assert seen == [("mode", -0.1), ("approach", 0.0), ("statustext", 1.0), ("abort_land", 2.0),
                        ("command", 2.6), ("statustext", 9.0), ("end", 3.0)]

    def test_that_a_log_without_events_replays_without_them(self, tmp_path: Path) -> None:
        from gcs.flight.event_log import EVENT_LOG_NAME
        from gcs.view.replay import EVENTS_FILE

        assert EVENTS_FILE == EVENT_LOG_NAME  # the file the flight writes
        assert load_log(self._log(tmp_path)).events == []

    def test_that_a_directory_without_a_log_is_refused_by_name(self, tmp_path: Path) -> None:
        with pytest.raises(ValueError, match=r"mission\.yaml: not found"):
            load_log(tmp_path)
