"""The command line's inputs: an output folder the user names is checked the same way
by every command (exit 2, no traceback); ``--address`` where nothing answers is a clear error
within the issue's 10 s (exit 2); the ``tune`` extra brings what ``ray://`` needs."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
from browser import free_port
from wbmc.app.cli import main as wbmc_main
from wbmc.app.output import output_dir

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

REPO = Path(__file__).resolve().parents[1]
QUICK = str(REPO / "tune" / "quick.toml")
COMMANDS = {  # every command with --out: its arguments before --out
    "run": ["run", "stand", "--quiet", "--duration", "0.05"],
    "tune": ["tune", QUICK, "--quiet"],
    "figure": ["figure", "fig4"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("where", ["a_file", "a_file/sub", "a_file/sub/deeper"])
def test_an_out_under_a_file_is_exit_2_for_every_command(
    command: str, where: str, tmp_path: Path, capsys
) -> None:
    (tmp_path / "a_file").write_text("not a folder")
    out = tmp_path / where
    code = wbmc_main([*COMMANDS[command], "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"--out: {tmp_path / 'a_file'} is a file, not a folder" in err
    assert "Traceback" not in err and "internal error" not in err
    assert (tmp_path / "a_file").read_text() == "not a folder"
    assert not list(tmp_path.glob("wbmc-error.log"))


def test_the_out_helper_creates_only_when_asked(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b"
    assert output_dir(target) == target and not target.exists()
    assert output_dir(target, create=True).is_dir()
    (tmp_path / "f").write_text("")
    with pytest.raises(ValueError, match=r"^--save: .* is a file, not a folder"):
        output_dir(tmp_path / "f" / "x", flag="--save", create=True)


def test_an_unreachable_address_is_exit_2_within_10_s(tmp_path: Path) -> None:
    """``ray://127.0.0.1:<a free port>``: nothing answers there. The whole command (Python and
    Ray imported, the spec checked) ends within the issue's 10 s, naming the flag (the test
    gives it 20 s on a loaded machine); before, Ray Client retried for 25-30 s and it exited
    3."""
    address = f"ray://127.0.0.1:{free_port()}"
    out = tmp_path / "out"
    try:  # a generous bound on a loaded machine, still short of the old retries' 25-30 s
        proc = subprocess.run(
            [sys.executable, "-m", "wbmc.app.cli", "tune", QUICK, "--out", str(out), "--quiet",
             "--address", address],
            cwd=REPO, capture_output=True, text=True, timeout=20, stdin=subprocess.DEVNULL,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        pytest.fail("wbmc tune with an unreachable address still running after 20 s")
    assert proc.returncode == 2, proc.stderr
    assert f"--address {address}: no Ray cluster answers at 127.0.0.1:" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()  # refused before anything was written


def test_a_bad_address_port_is_exit_2(tmp_path: Path, capsys) -> None:
    code = wbmc_main(["tune", QUICK, "--out", str(tmp_path / "o"), "--address", "ray://h:99999"])
    assert code == 2
    assert "--address ray://h:99999: the port must be a number in [1, 65535]" in (
        capsys.readouterr().err
    )


def test_the_tune_extra_installs_ray_client() -> None:
    """``ray://`` needs Ray Client (``ray[client]``: grpcio); the ``tune`` extra and the test
    extra that pulls it name it, and it is installed here."""
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for extra in ("tune", "test"):
        ray_req = next(r for r in extras[extra] if r.startswith("ray["))
        assert "client" in ray_req.split("]")[0], (extra, ray_req)
    assert importlib.util.find_spec("grpc") is not None
