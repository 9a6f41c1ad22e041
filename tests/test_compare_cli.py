"""The CLI part: ``wbmc compare SCENE --out DIR --set NAME.FIELD=VALUE --from T``.

Bad input is exit 2 naming the field (and nothing is written); B shares A's trajectory bit for
bit before ``T`` (checked on the recording's rows, apart from the command's own comparison); a
no-op override changes nothing; a real one parts the runs after ``T``; A is what ``wbmc run``
gives for the same scene; a fall of B stops neither A nor the files (exit 1); the one .rrd
holds both runs. Short runs only (at most 1.2 s of sim time).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from wbmc.app.cli import main as wbmc_main
from wbmc.app.compare import parse_overrides, read_runs
from wbmc.app.recording import Q_PATH

SCENE = "push_recovery"  # its first push comes at 1.0 s
REAL = ["--set", "mom_j.weight=0", "--from", "0.95", "--duration", "1.2"]  # across the push
RATE_HZ = 100.0  # the recording's default rate


def compare(tmp: Path, *args: str, scene: str = SCENE) -> tuple[int, dict[str, Any] | None]:
    code = wbmc_main(["compare", scene, "--out", str(tmp), "--quiet", *args])
    path = tmp / "compare.json"
    return code, (json.loads(path.read_text()) if path.exists() else None)


@pytest.fixture(scope="module")
def real(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict[str, Any], Path]:
    out = tmp_path_factory.mktemp("real")
    code, result = compare(out, *REAL)
    assert result is not None
    return code, result, out


# ------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--set", "mom_j.wieght=0"], ["mom_j.wieght", "unknown field", "gain"]),
        (["--set", "mom_j.weight=-1"], ["mom_j.weight", "[0, inf)"]),
        (["--set", "min_eff.reading=bogus"], ["min_eff.reading", "gradient"]),
        (["--set", "nobody.weight=1"], ["nobody", "mom_j", "ee_r_wrist"]),
        (["--set", "jlim.margins={Bogus = 0.1}"], ["jlim.margins.Bogus", "unknown joint"]),
        (["--set", "ee_r_wrist.target=[0.3, -0.2]"], ["ee_r_wrist.target", "3 finite numbers"]),
        (["--set", "mom_j.weight"], ["--set", "NAME.FIELD=VALUE"]),
        (["--set", "mom_j.weight=[1,"], ["mom_j.weight", "not a TOML value"]),
        (["--set", "mom_j.weight=1", "--set", "mom_j.weight=2"], ["mom_j.weight", "twice"]),
        (["--from", "0.7"], ["--from", "[0, 0.6] s"]),
        (["--from", "-0.1"], ["--from", "[0, 0.6] s"]),
        (["--from", "nan"], ["--from"]),
        (["--log-rate", "0"], ["--log-rate"]),
    ],
)
def test_bad_input_is_exit_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], names: list[str]
) -> None:
    out = tmp_path / "out"
    code, _ = compare(out, "--duration", "0.6", *args)
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("wbmc compare: error: ") and "Traceback" not in err
    for name in names:
        assert name in err, (name, err)
    assert not out.exists()  # checked before anything ran or was written


def test_a_duration_out_of_range_is_exit_2(tmp_path: Path, capsys) -> None:
    code, _ = compare(tmp_path / "out", "--duration", "0")
    assert code == 2 and "--duration" in capsys.readouterr().err


def test_overrides_are_toml_values() -> None:
    parsed = parse_overrides(
        [
            "mom_j.weight=0",
            "mom_j.enabled=false",
            "ee_r_wrist.target=[0.3,-0.2,0.9]",
            "jlim.margins={RKneeSag = 0.1}",
            "min_eff.reading=sign_effort",  # a bare word: a string
            'min_eff.gain="x"',
        ]
    )
    assert parsed == {
        "mom_j": {"weight": 0, "enabled": False},
        "ee_r_wrist": {"target": [0.3, -0.2, 0.9]},
        "jlim": {"margins": {"RKneeSag": 0.1}},
        "min_eff": {"reading": "sign_effort", "gain": "x"},
    }


# ------------------------------------------------------------------------------- the runs


def test_compare_json_keys_and_types(real) -> None:
    code, result, out = real
    assert code == 0
    for name in ("compare.json", "compare.png", "recording.rrd"):
        assert (out / name).stat().st_size > 0
    assert not list(out.glob("*.part.rrd"))  # the runs' own files were joined
    assert isinstance(result["max_abs_q_diff_rad"], float)
    assert isinstance(result["first_difference_s"], float)
    assert result["from_s"] == 0.95 and result["from_tick"] == 950
    assert result["applied_at_s"] == 0.95 and result["compared_ticks"] == 1200
    assert result["overrides"] == {"mom_j": {"weight": 0}}
    for key in ("a", "b"):
        m = result[key]
        assert m["scene"] == SCENE and m["fell"] is False and m["diverged"] is False
        assert m["sim_time_s"] == 1.2
        assert m["focus_joint"] == "RKneeSag"
        assert isinstance(m["final_joint_angles_rad"], dict) and isinstance(m["effort_end"], float)
        assert m["recording_complete"] is True and m["rerun_rows_dropped"] == 0


def test_a_equals_wbmc_run(real, tmp_path: Path) -> None:
    """A is the scene as written: the metrics ``wbmc run`` writes for the same scene and
    duration (every key that does not depend on the wall clock)."""
    _, result, _ = real
    assert wbmc_main(["run", SCENE, "--out", str(tmp_path), "--quiet", "--duration", "1.2"]) == 0
    ran = json.loads((tmp_path / "metrics.json").read_text())
    clock = {"wall_time_s", "realtime_factor"}
    assert set(ran) == set(result["a"])  # the same keys as metrics.json
    assert {k: v for k, v in ran.items() if k not in clock} == {
        k: v for k, v in result["a"].items() if k not in clock
    }


def test_b_is_a_before_t_and_parts_after(real) -> None:
    """The command's ``first_difference_s`` is at or after T, and the recording agrees on its
    own: every row of /q before T identical in A and B (exact float64), a difference after."""
    _, result, out = real
    first = result["first_difference_s"]
    # exactly one tick after T: B's torque differs at T, its angles from the next tick on
    # (a tolerance on the difference, or a tick early, would give another time)
    assert first == pytest.approx(0.95 + 0.001, abs=1e-9)
    assert result["max_abs_q_diff_rad"] > 1e-3  # the push meets a robot without MomJ
    runs = read_runs(out / "recording.rrd")
    t_a, q_a = _q_rows(runs["A"])
    t_b, q_b = _q_rows(runs["B"])
    np.testing.assert_array_equal(t_a, t_b)
    assert len(t_a) == round(1.2 * RATE_HZ)  # every row of both runs
    before = t_a < 0.95
    assert before.sum() == 95
    assert np.array_equal(q_a[before], q_b[before])  # bit for bit
    differs = np.flatnonzero(np.any(q_a != q_b, axis=1))
    assert differs.size and t_a[differs[0]] >= first - 1e-9
    recorded = float(np.max(np.abs(q_a - q_b)))
    assert 1e-3 < recorded <= result["max_abs_q_diff_rad"]  # rows are a subset of the ticks
    assert result["a"]["effort_end"] != result["b"]["effort_end"]


def test_a_no_op_override_changes_nothing(tmp_path: Path) -> None:
    """Setting values to what they are (weights 1, as the scene says) from 0.2 s: B is A."""
    code, result = compare(
        tmp_path, "--set", "mom_j.weight=1.0", "--set", "jlim.enabled=true", "--from", "0.2",
        "--duration", "0.4",
    )  # fmt: skip
    assert code == 0 and result is not None
    assert result["first_difference_s"] is None
    assert result["max_abs_q_diff_rad"] == 0.0
    clock = {"wall_time_s", "realtime_factor"}
    a = {k: v for k, v in result["a"].items() if k not in clock}
    assert a == {k: v for k, v in result["b"].items() if k not in clock}


def test_overrides_from_the_end_are_never_applied(tmp_path: Path) -> None:
    """T = the duration: the tick at T never runs, so B is A (and says so)."""
    code, result = compare(
        tmp_path, "--set", "mom_j.weight=0", "--from", "0.3", "--duration", "0.3"
    )
    assert code == 0 and result is not None
    assert result["applied_at_s"] is None and result["first_difference_s"] is None
    assert result["max_abs_q_diff_rad"] == 0.0


def test_a_fall_of_b_stops_neither_a_nor_the_files(tmp_path: Path) -> None:
    """LMomCOM 1000 times stronger from 0.2 s throws B over (at ~0.35 s); A stands to the
    end, the files are written, exit 1."""
    code, result = compare(
        tmp_path, "--set", "lin_mom_com.weight=1000", "--from", "0.2", "--duration", "0.6",
        scene="stand",
    )  # fmt: skip
    assert code == 1 and result is not None
    assert result["a"]["fell"] is False and result["a"]["sim_time_s"] == 0.6
    assert result["b"]["fell"] is True and result["b"]["sim_time_s"] < 0.6
    assert result["compared_until_s"] == result["b"]["sim_time_s"]
    assert 0.2 <= result["first_difference_s"] < result["b"]["sim_time_s"]
    runs = read_runs(tmp_path / "recording.rrd")
    t_a, _ = _q_rows(runs["A"])
    t_b, _ = _q_rows(runs["B"])
    assert t_a[-1] > 0.55 and t_b[-1] <= result["b"]["sim_time_s"]
    assert (tmp_path / "compare.png").stat().st_size > 0


def _q_rows(temporal: dict[str, dict[str, list]]) -> tuple[np.ndarray, np.ndarray]:
    cols = temporal[Q_PATH]
    t = np.array(cols["sim_time"], dtype=np.int64) / 1e9
    return t, np.array(cols["Scalars:scalars"], dtype=np.float64)


def test_an_out_under_a_file_is_exit_2(tmp_path: Path, capsys) -> None:
    (tmp_path / "a_file").write_text("")
    code, _ = compare(tmp_path / "a_file" / "sub", "--duration", "0.05")
    assert code == 2 and "--out" in capsys.readouterr().err
