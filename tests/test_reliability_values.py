"""Values that pass a range check and still break the arithmetic, and runs that fail at once:
a realism knob is 0 (off) or at least a physical floor, in the page as in a scene file; a run
whose first control tick fails still writes its metrics (exit 1, not a bug). Also the realism
arithmetic where a mutation would hide: the encoder rounds (not floors), the CoM offset moves
each link's CoM by exactly the knob."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wbmc.realism import FLOOR, REALISM_RULES, Realism, RealismSettings
from wbmc.validation import ValidationError

REPO = Path(__file__).resolve().parent.parent
N = 4


class Done:
    """``wbmc ARGS`` run in this process (what a subprocess gives: exit code, stdout, stderr;
    no interpreter started per case)."""

    def __init__(self, capsys: pytest.CaptureFixture, *args: str) -> None:
        from wbmc.app.cli import main as wbmc_main

        capsys.readouterr()
        self.returncode = wbmc_main(list(args))
        self.stdout, self.stderr = capsys.readouterr()


@pytest.mark.parametrize("value", [1e-320, 5e-324, 0.5 * FLOOR, -1e-12])
@pytest.mark.parametrize("knob", [k for k in REALISM_RULES if k != "seed"])
def test_a_value_below_the_floor_is_refused(knob: str, value: float) -> None:
    with pytest.raises(ValidationError, match=rf"realism.{knob}: must be 0 \(off\) or"):
        RealismSettings.parse({knob: value})
    assert RealismSettings.parse({knob: 0.0}) == RealismSettings()  # 0 is off
    low = RealismSettings.parse({knob: FLOOR})  # the floor itself is allowed
    assert getattr(low, knob) == FLOOR


def test_a_scene_with_a_subnormal_resolution_is_exit_2(tmp_path: Path, capsys) -> None:
    scene = tmp_path / "tiny.toml"
    scene.write_text(
        'name = "tiny"\nkeyframe = "stand"\nduration = 0.05\n'
        "[realism]\nencoder_resolution_rad = 1e-320\n"
    )
    done = Done(capsys, "run", str(scene), "--out", str(tmp_path / "o"), "--quiet")
    assert done.returncode == 2, done.stdout + done.stderr
    assert "realism.encoder_resolution_rad" in done.stderr and "Traceback" not in done.stderr


def test_a_run_whose_first_tick_fails_writes_its_metrics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import wbmc.app.cli

    from wbmc.sim import Simulation

    def fails(self):  # noqa: ANN001, ANN202
        self.status.diverged = True
        self.status.message = "step failed: the controller returned NaN"
        return None

    monkeypatch.setattr(Simulation, "step", fails)
    code = wbmc.app.cli.main(["run", "stand", "--out", str(tmp_path / "o"), "--quiet", "--duration",
                         "0.05"])  # fmt: skip
    assert code == 1  # the run diverged: not a bug
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["diverged"] and metrics["sim_time_s"] == 0.0
    assert metrics["effort_start"] is None and "NaN" in metrics["status"]


def _realism(**knobs: float) -> Realism:
    return Realism(
        RealismSettings(**knobs), N, 1e-3, True, np.arange(7, 7 + N), np.arange(6, 6 + N)
    )


def test_the_encoder_rounds_to_the_nearest_step() -> None:
    r = _realism(encoder_resolution_rad=0.01)
    q = np.r_[np.zeros(3), 1.0, np.zeros(3), [0.0171, -0.0171, 0.0049, 0.0251]]
    sensed, _ = r.sense(q, np.zeros(6 + N))
    np.testing.assert_allclose(sensed[7:], [0.02, -0.02, 0.0, 0.03], atol=1e-15)


def test_the_com_offset_moves_each_links_com_by_the_knob() -> None:
    from tests.test_realism import _scene_sim

    nominal = _scene_sim()
    sim = _scene_sim(com_offset_m=0.01, seed=5)
    model, ref = sim.controller.robot.pin, nominal.controller.robot.pin
    for i in range(1, model.njoints):
        if ref.inertias[i].mass == 0:
            continue
        assert model.inertias[i].mass == pytest.approx(ref.inertias[i].mass, rel=1e-12)
        moved = np.linalg.norm(model.inertias[i].lever - ref.inertias[i].lever)
        assert moved == pytest.approx(0.01, rel=1e-9), model.names[i]


def _run(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "wbmc.app.cli", "run", "gc_only", "--out", str(out), "--quiet",
         "--duration", "0.02", *extra],
        capture_output=True, text=True, cwd=REPO, timeout=120,
    )  # fmt: skip


@pytest.mark.parametrize("name", ["metrics.json", "recording.rrd", "figure.png"])
def test_an_output_file_that_is_a_directory_is_exit_2(tmp_path: Path, name: str, capsys) -> None:
    (tmp_path / name).mkdir()
    done = Done(capsys, "run", "gc_only", "--out", str(tmp_path), "--quiet", "--duration", "0.02")
    assert done.returncode == 2, done.stdout + done.stderr
    assert f"cannot write {tmp_path / name}: it is a directory" in done.stderr
    assert "please report" not in done.stderr and "Traceback" not in done.stderr


def test_a_fifo_in_place_of_the_recording_does_not_block(tmp_path: Path) -> None:
    import os

    os.mkfifo(tmp_path / "recording.rrd")
    done = _run(tmp_path)  # (the timeout of 120 s would fail the test: it used to block)
    assert done.returncode == 2 and "not a regular file" in done.stderr


def test_a_full_disk_is_exit_2_naming_the_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    import errno

    import wbmc.app.cli

    real = Path.write_text

    def full(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        if self.name == "metrics.json":
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    out = tmp_path / "o"
    assert (
        wbmc.app.cli.main(["run", "gc_only", "--out", str(out), "--quiet", "--duration", "0.02"])
        == 2
    )
    err = capsys.readouterr().err
    assert f"cannot write {out / 'metrics.json'}: No space left on device" in err


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("mom_j.weight=1\nmom_j.gain=5", "on one line"),
        ("mom_j.weight=0\n[mom_j]\ngain=5", "on one line"),
        ("mom_j.weight=1\x07", "control character"),
        ("mom_j.weight=" + "[" * 1000 + "]" * 1000, "nested 1000 deep; at most 8"),
        ("mom_j.weight=" + "[" * 9 + "1" + "]" * 9, "nested 9 deep"),
    ],
)
def test_one_set_is_one_field_and_one_value(
    item: str, message: str, tmp_path: Path, capsys
) -> None:
    done = Done(capsys, "compare", "stand", "--out", str(tmp_path / "o"), "--set", item,
                "--duration", "0.01", "--quiet")  # fmt: skip
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr and "Traceback" not in done.stderr


def test_a_value_nested_within_the_limit_parses() -> None:
    from wbmc.app.compare import parse_overrides

    deep = "[" * 8 + "1" + "]" * 8
    assert parse_overrides([f"jlim.margin={deep}"])["jlim"]["margin"] == eval(deep)  # noqa: S307
