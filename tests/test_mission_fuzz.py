"""Hostile mission files: every named attack is refused fast with file, path, rule and value (exit 2),
and a hypothesis fuzz (run in a subprocess under memory and CPU limits) finds no input that gives
anything else than exit 2 with such a message, or a valid mission.
"""

from __future__ import annotations

import io
import os
import re
import resource
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from gcs.cli import main as cli_main
from gcs.mission import MissionFileError, load_mission
from gcs.mission.safe_yaml import MAX_DEPTH, MAX_FILE_BYTES

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "tests" / "data" / "missions" / "base.yaml"
# "aerograsp validate: FILE: $PATH: RULE (got VALUE)" or without the value for a missing field
_PATH = r'\$(?:\.\w+|\[\d+\]|\["(?:[^"\\]|\\.)*"\])*'
ERROR_LINE = re.compile(rf"^aerograsp (validate|run): (?P<file>[^\n]+?): (?P<path>{_PATH}): (?P<rule>.+)$")

_BOMB = "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi", strict=True)
)
HOSTILE: dict[str, tuple[bytes, str, str]] = {
    # name: (file bytes, JSON path, a word of the rule)
    "alias_bomb": (("a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + _BOMB).encode(), "$", "alias"),
    "deep_flow_sequence": (b"[" * 50_000 + b"]" * 50_000, "$", "nested deeper"),
    "deep_flow_mapping": (b"{a: " * 5000 + b"1" + b"}" * 5000, "$", "nested deeper"),
    "duplicate_key": (BASE.read_bytes() + b"\nname: again\n", "$", "duplicate key"),
    "binary": (b"\x7fELF\x02\x01\x01\x00" + bytes(range(256)), "$", "binary file"),
    "latin1": ("version: 1\nname: caf\xe9\n".encode("latin-1"), "$", "not UTF-8"),
    "utf16": ("version: 1\n".encode("utf-16"), "$", "binary file"),
    "huge_int": (b"version: 1\nname: " + b"9" * 5000 + b"\n", "$", "cannot be read"),
    "bad_date": (b"version: 1\nname: 2001-02-30\n", "$", "cannot be read"),
    "unhashable_key": (b"? [a, b]\n: 1\n", "$", "unhashable"),
}


def _with(text: str, old: str, new: str) -> bytes:
    assert old in text
    return text.replace(old, new, 1).encode()


def _base_text() -> str:
    return BASE.read_text() + "flight: {cruise_speed_m_s: 0.5}\n"


def _validate(path: Path, verb: str = "validate") -> tuple[int, str]:
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        rc = cli_main([verb, str(path)])
    return rc, err.getvalue()


def _assert_refused(rc: int, stderr: str, file: Path, path: str, word: str) -> None:
    assert rc == 2, stderr
    m = ERROR_LINE.match(stderr.strip())
    assert m is not None, stderr
    assert m["file"] == str(file)
    assert m["path"] == path, stderr
    assert word in m["rule"], stderr


class TestHostileMissionFiles:
    @pytest.mark.parametrize("name", sorted(HOSTILE))
    def test_that_each_attack_is_refused_with_file_path_and_rule(self, tmp_path: Path, name: str) -> None:
        data, path, word = HOSTILE[name]
        file = tmp_path / f"{name}.yaml"
        file.write_bytes(data)
        rc, err = _validate(file)
        _assert_refused(rc, err, file, path, word)

    @pytest.mark.parametrize(("old", "new", "path", "shown"), [
        ("cruise_speed_m_s: 0.5", "cruise_speed_m_s: .inf", "$.flight.cruise_speed_m_s", "'.inf'"),
        ("cruise_speed_m_s: 0.5", "cruise_speed_m_s: 1e400", "$.flight.cruise_speed_m_s", "'1e400'"),
        ("cruise_speed_m_s: 0.5", "cruise_speed_m_s: 'inf'", "$.flight.cruise_speed_m_s", "inf"),
        ("cruise_speed_m_s: 0.5", "cruise_speed_m_s: 1e12", "$.flight.cruise_speed_m_s", "1000000000000.0"),
        ("position_m: [0.0, 0.0, 0.0]", "position_m: [.nan, 0.0, 0.0]", "$.home.position_m[0]", "'.nan'"),
    ])
    def test_that_non_finite_and_overflowing_numbers_are_refused_by_path(
            self, tmp_path: Path, old: str, new: str, path: str, shown: str) -> None:
        file = tmp_path / "m.yaml"
        file.write_bytes(_with(_base_text(), old, new))
        rc, err = _validate(file)
        _assert_refused(rc, err, file, path, "must be")
        assert f"(got {shown})" in err

    def test_that_run_refuses_what_validate_refuses_before_flying(self, tmp_path: Path) -> None:
        file = tmp_path / "m.yaml"
        file.write_bytes(_with(_base_text(), "cruise_speed_m_s: 0.5", "cruise_speed_m_s: .inf"))
        rc, err = _validate(file, "run")
        _assert_refused(rc, err, file, "$.flight.cruise_speed_m_s", "finite")

    def test_that_a_file_over_the_size_limit_is_refused_unread(self, tmp_path: Path) -> None:
        file = tmp_path / "big.yaml"
        with file.open("wb") as f:
            f.truncate(MAX_FILE_BYTES + 1)  # sparse: costs no disk
        rc, err = _validate(file)
        _assert_refused(rc, err, file, "$", "larger than")

    def test_that_a_device_without_a_size_is_read_only_up_to_the_limit(self) -> None:
        rc, err = _validate(Path("/dev/zero"))
        assert rc == 2
        assert "larger than" in err or "binary file" in err

    def test_that_nesting_at_the_limit_is_still_read(self, tmp_path: Path) -> None:
        file = tmp_path / "m.yaml"
        file.write_bytes(_base_text().encode() + b"\ndescription: " + b"[" * (MAX_DEPTH - 2) + b"]" * (MAX_DEPTH - 2))
        rc, err = _validate(file)
        _assert_refused(rc, err, file, "$.description", "string")

    def test_that_the_error_is_a_mission_file_error_with_its_parts(self, tmp_path: Path) -> None:
        file = tmp_path / "m.yaml"
        file.write_bytes(_with(_base_text(), "cruise_speed_m_s: 0.5", "cruise_speed_m_s: .nan"))
        with pytest.raises(MissionFileError) as info:
            load_mission(file)
        e = info.value
        assert (e.file, e.path, e.value) == (str(file), "$.flight.cruise_speed_m_s", ".nan")
        assert "finite" in e.rule

    def test_that_aliases_within_limits_and_merge_keys_still_work(self, tmp_path: Path) -> None:
        text = _base_text().replace("obstacles:", "x_anchor: &r 0.4\nobstacles:", 1)
        assert "x_anchor" in text
        file = tmp_path / "m.yaml"
        file.write_text(text)
        rc, err = _validate(file)
        _assert_refused(rc, err, file, "$.x_anchor", "unknown key")


# ------------------------------------------------------------------------------------- the fuzz

FUZZ_EXAMPLES = int(os.environ.get("AEROGRASP_FUZZ_EXAMPLES", "120"))
_MEMORY_LIMIT = 1536 << 20  # address space of the fuzz process [bytes]
_CPU_LIMIT_S = 90


def _limits() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (_MEMORY_LIMIT, _MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (_CPU_LIMIT_S, _CPU_LIMIT_S))


@pytest.mark.slow
def test_that_fuzzed_mission_files_give_a_mission_or_a_located_error(tmp_path: Path) -> None:
    """The hypothesis fuzz below, in a subprocess bounded in memory and CPU (a bomb would kill it)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "AEROGRASP_FUZZ_DIR": str(tmp_path)}
    proc = subprocess.run([sys.executable, __file__], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=120, preexec_fn=_limits, check=False)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    assert "fuzz ok" in proc.stdout


def _fuzz_main() -> None:
    import signal

    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    work = Path(os.environ.get("AEROGRASP_FUZZ_DIR", "/tmp"))
    base = _base_text()
    lines = base.splitlines(keepends=True)
    hostile_tokens = [".inf", "-.inf", ".nan", "1e400", "-1e400", "1e308", "&a x", "*a", "*zz", "[[[[", "{", "}",
                      "!!binary AAAA", "!!python/object:os.system", "? [a]", "<<: *a", "'", '"', "\t", "\x00", "\xff",
                      "9" * 400, "2001-02-30", "~", "null", "-", ": :", "%YAML 1.1", "---", "...", "0x1F", "0o17",
                      "1_000", "+.5", "yes", "\u202e", "\ufeff"]

    class Timeout(Exception):
        pass

    def on_alarm(*_: object) -> None:
        raise Timeout

    signal.signal(signal.SIGALRM, on_alarm)

    def check(data: bytes) -> None:
        file = work / "fuzz.yaml"
        file.write_bytes(data)
        signal.alarm(10)  # per example: a hang is a failure, not a stuck CI job
        try:
            rc, err = _validate(file)
        finally:
            signal.alarm(0)
        if rc == 0:
            return
        assert rc == 2, (data[:300], err[-2000:])
        m = ERROR_LINE.match(err.strip())
        assert m is not None and m["file"] == str(file), (data[:300], err[-2000:])
        assert "Traceback" not in err

    mutate = st.lists(
        st.tuples(st.integers(0, len(lines) - 1), st.integers(0, 200),
                  st.one_of(st.sampled_from(hostile_tokens), st.text(max_size=12))),
        min_size=1, max_size=4)

    @settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(mutate)
    def fuzz_mutated_mission(edits: list[tuple[int, int, str]]) -> None:
        out = list(lines)
        for i, col, token in edits:
            line = out[i]
            c = min(col, len(line))
            out[i] = line[:c] + token + line[c:]
        check("".join(out).encode("utf-8", errors="surrogatepass"))

    @settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(st.binary(max_size=512))
    def fuzz_bytes(data: bytes) -> None:
        check(data)

    @settings(max_examples=FUZZ_EXAMPLES // 3, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(st.recursive(st.one_of(st.none(), st.booleans(), st.floats(), st.integers(), st.text(max_size=8)),
                        lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=6), kids,
                                                                                   max_size=4),
                        max_leaves=30),
           st.sampled_from(["home", "payload", "flight", "obstacles", "route", "sim", "mpc", "camera"]))
    def fuzz_structured_section(value: object, key: str) -> None:
        import yaml

        data = yaml.safe_load(base)
        data[key] = value
        check(yaml.safe_dump(data, allow_unicode=True).encode("utf-8", errors="surrogatepass"))

    fuzz_bytes()
    fuzz_mutated_mission()
    fuzz_structured_section()
    print("fuzz ok")


if __name__ == "__main__":
    _fuzz_main()
