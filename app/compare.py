"""``wbmc compare SCENE --out DIR [--set NAME.FIELD=VALUE ...] [--from T] [--duration S]``.

The playground's what-if, headless: run A is the scene as written; run B is a second
simulation of the same scene, stepped in lockstep with A (one tick of A, one tick of B, so a fall
of one does not stop the other), whose attractors get the ``--set`` overrides
(:meth:`~wbmc.attractors.Attractor.update`) just before the tick at ``T`` (the tick index
``round(T / timestep)``). The loop is deterministic, so B is A bit for bit before ``T``.

Writes into ``DIR``:

- ``compare.json``: ``a`` and ``b`` (each run's metrics, the keys of ``wbmc run``'s
  ``metrics.json``), ``max_abs_q_diff_rad`` (the largest joint angle difference over the ticks
  both ran), ``first_difference_s`` (the sim time of the first tick where any joint angle of A
  and B differs, exact ``!=`` on the float64 ``qpos``; ``null`` if never), and the inputs.
- ``compare.png`` (:mod:`wbmc.app.compare_figure`): the studied joint's angle, its total and
  gravity-compensation torques, and the measures, for A and B.
- ``recording.rrd``: both runs, as two Rerun recordings of application ``wbmc`` (recording
  names ``A`` and ``B``) in one file, each recorded as ``wbmc run`` records (every channel of
  :mod:`wbmc.app.recording`) and the two merged by the bundled ``rerun rrd merge``. The viewer shows
  them as two recordings sharing one layout; :func:`read_runs` reads them back apart
  (:func:`wbmc.app.recording.read_rrd` reads the first, A).
"""

from __future__ import annotations

import json
import textwrap
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from wbmc.app.headless import check_log_rate, focus_joint, run_metrics, run_steps
from wbmc.app.output import output_dir

from wbmc.attractors import Attractor
from wbmc.measures import measures
from wbmc.scene import Scene, attractor_checkers, load_scene, resolve_scene, simulation_from_scene
from wbmc.sim import Simulation
from wbmc.trace import Trace
from wbmc.validation import ValidationError, choices

if TYPE_CHECKING:
    from wbmc.app.recording import Recorder

Overrides = dict[str, dict[str, Any]]  # {attractor name: {field: value}}, in the order given
RUN_LABELS = ("A", "B")  # the runs' recording names
PART_SUFFIX = ".part.rrd"  # each run's own file while it records (joined, then removed)


# ------------------------------------------------------------------------------- the inputs


def parse_overrides(items: Sequence[str]) -> Overrides:
    """``["mom_j.weight=0", "ee_r_wrist.target=[0.3,-0.2,0.9]"]`` -> ``{mom_j: {"weight":
    0}, ...}``. VALUE is a TOML value (``0.5``, ``true``, ``[1, 2, 3]``, ``{knee = 0.1}``,
    ``"text"``); a bare word that is not one (``position``) is taken as a string. A
    ``ValueError`` naming ``--set`` for a malformed item or a field given twice."""
    out: Overrides = {}
    for item in items:
        if any(ord(c) < 32 or ord(c) == 127 for c in item):
            raise ValueError(
                f"--set {item!r}: one NAME.FIELD=VALUE per --set, on one line (no newline or "
                "control character)"
            )
        key, sep, text = item.partition("=")
        key, text = key.strip(), text.strip()
        name, dot, fname = key.partition(".")
        if not sep or not dot or not name or not fname or "." in fname or not text:
            raise ValueError(
                f"--set {item!r}: expected NAME.FIELD=VALUE (an attractor of the scene, one of "
                "its fields, a TOML value), e.g. mom_j.weight=0.5"
            )
        fields = out.setdefault(name, {})
        if fname in fields:
            raise ValueError(f"--set {key}: given twice; give each field once")
        fields[fname] = toml_value(text, key)
    return out


MAX_VALUE_DEPTH = 8  # [[...]] nesting of one --set value (a joint table is 1 deep)


def toml_value(text: str, key: str) -> Any:
    """One TOML value from its text (a bare word that is no TOML value: that string).

    Raises:
        ValueError: naming ``--set KEY``: not a TOML value, or nested deeper than
            :data:`MAX_VALUE_DEPTH`.
    """
    depth = level = 0
    for c in text:
        level += c in "[{"
        level -= c in "]}"
        depth = max(depth, level)
    if depth > MAX_VALUE_DEPTH:
        raise ValueError(
            f"--set {key}: the value is nested {depth} deep; at most {MAX_VALUE_DEPTH}"
        )
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except RecursionError:
        raise ValueError(f"--set {key}: the value is nested too deep") from None
    except tomllib.TOMLDecodeError:
        if text.replace("_", "").replace("-", "").isalnum():
            return text  # a choice written without quotes: the field's rule judges it
        raise ValueError(
            f"--set {key}: {text!r} is not a TOML value (a number, true/false, a string, "
            "[x, y, z], {joint = value})"
        ) from None


def apply_overrides(
    attractors: Sequence[Attractor], overrides: Overrides, joints: Sequence[str] | None = None
) -> None:
    """Set the overrides on ``attractors`` by name, checked as the scene's fields are (each
    field's rule, a joint table's keys among the model's ``joints``), each attractor's fields
    at once with :meth:`~wbmc.attractors.Attractor.update`. A
    :class:`~wbmc.validation.ValidationError` names an unknown attractor or field, or a refused
    value, with what is allowed; apply to a throwaway set first to check without changing."""
    by_name = {a.name: a for a in attractors}
    for name in overrides:
        if name not in by_name:
            raise ValidationError((name,), "not an attractor of the scene", choices(by_name))
    for name, fields in overrides.items():
        attractor = by_name[name]
        rules = attractor_checkers(type(attractor), joints)
        checked = {  # an unknown field: update() names it, with the fields allowed
            key: rules[key].check(value, (name, key)) if key in rules else value
            for key, value in fields.items()
        }
        attractor.update(**checked)


def from_tick(t_from: float, total: float, dt: float) -> int:
    """The tick index B's overrides are applied before: ``round(T / timestep)``, T in [0,
    duration]."""
    if not (np.isfinite(t_from) and 0.0 <= t_from <= total):
        raise ValueError(
            f"--from: must be a finite time in [0, {total:g}] s (the run's duration), got {t_from}"
        )
    return int(round(t_from / dt))


# ------------------------------------------------------------------------------- the runs


@dataclass
class CompareRun:
    """One of the two runs: its simulation, trace, recorder and wall time."""

    label: str
    sim: Simulation
    trace: Trace
    recorder: Recorder
    wall_s: float = 0.0  # [s] the wall time of this run's steps
    running: bool = True

    def step(self) -> bool:
        """One tick (traced and recorded); False once the run has stopped (fell, diverged)."""
        if not self.running:
            return False
        t0 = time.perf_counter()
        res = self.sim.step()
        if res is not None:
            self.trace.add(res)
            if self.recorder.wants(res.state.time):
                state = res.state
                self.recorder.log_tick(
                    state.time, res.out, state.q_joints, measures(state), res.pushes
                )
        self.wall_s += time.perf_counter() - t0
        self.running = res is not None
        return self.running


@dataclass
class Difference:
    """Where A's and B's joint angles part (:meth:`add` after each tick both ran)."""

    first_s: float | None = None  # [s] the sim time of the first tick they differ
    max_abs_rad: float = 0.0  # [rad] the largest |q_A - q_B| so far
    ticks: int = 0
    last_s: float = 0.0  # [s] the sim time of the last tick compared
    _idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def add(self, a: Simulation, b: Simulation) -> None:
        if not self._idx.size:
            self._idx = np.asarray(a.robot.mj_qpos_idx, dtype=int)
        q_a, q_b = a.data.qpos[self._idx], b.data.qpos[self._idx]
        self.ticks += 1
        self.last_s = float(a.data.time)
        if self.first_s is None and bool(np.any(q_a != q_b)):  # exact, on float64
            self.first_s = float(a.data.time)
        if self.first_s is not None:
            self.max_abs_rad = max(self.max_abs_rad, float(np.max(np.abs(q_a - q_b))))


def _recorder(sim: Simulation, label: str, joint: str, rate_hz: float, path: Path) -> Recorder:
    from wbmc.app.recording import Recorder

    recorder = Recorder(
        sim.robot.joint_names,
        [a.name for a in sim.attractors],
        rate_hz=rate_hz,
        focus_joint=joint,
        recording_id=f"wbmc-compare-{label}-{uuid.uuid4()}",
    )
    recorder.save(path)
    recorder.stream.send_recording_name(label)
    return recorder


def join_rrd(parts: Sequence[Path], path: Path, timeout_s: float = 300.0) -> Path:
    """Merge .rrd files into one holding each part's recordings (the bundled ``rerun rrd
    merge``: two files simply concatenated stream in the viewer, but their footers' manifests
    then disagree and ``rerun rrd verify`` and the readers refuse them); the parts are
    removed. A ``RuntimeError`` with the CLI's message when it fails.

    The merge writes ``<stem>.part.rrd`` beside ``path`` and renames it when done, so a
    ``path`` is never a partial file. An exception while it runs (an interrupt, the timeout)
    stops the child and removes the partial file; the child also dies with this process on
    Linux (a SIGKILL included), and its temp folder carries this process's id, so the next
    start's sweep (:func:`wbmc.app.recording.remove_stale_tmpdirs`) removes it after a SIGKILL."""
    import subprocess
    import tempfile

    from wbmc.app.recording import rerun_cli_env, rerun_cli_path
    from wbmc.app.recording.server import die_with_parent_preexec, stop_process, tmpdir_prefix

    path = Path(path)
    unfinished = path.with_name(path.stem + PART_SUFFIX)
    with tempfile.TemporaryDirectory(prefix=tmpdir_prefix()) as config_home:
        env = {**rerun_cli_env(config_home), "RUST_LOG": "warn"}
        with subprocess.Popen(
            [rerun_cli_path(), "rrd", "merge", *map(str, parts), "-o", str(unfinished)],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            preexec_fn=die_with_parent_preexec(),
        ) as proc:
            try:
                _, stderr = proc.communicate(timeout=timeout_s)
            except BaseException:  # an interrupt or the timeout: the child goes first
                stop_process(proc)
                unfinished.unlink(missing_ok=True)
                raise
    if proc.returncode != 0:
        unfinished.unlink(missing_ok=True)
        tail = stderr.decode(errors="replace").strip().splitlines()[-3:]
        raise RuntimeError(f"rerun rrd merge failed ({proc.returncode}): {' '.join(tail)}")
    unfinished.replace(path)
    for part in parts:
        part.unlink()
    return path


def read_runs(path: str | Path) -> dict[str, dict[str, dict[str, list]]]:
    """The temporal rows of each recording of an .rrd, by recording name (``A``, ``B``; a
    recording without one: its id), each as :func:`wbmc.app.recording.read_rrd`'s first result
    (``{entity path: {column: values}}``, sorted by sim time)."""
    from rerun.chunk import RrdReader
    from wbmc.app.recording.reader import add_columns, sort_by_time

    runs: dict[str, dict[str, dict[str, list]]] = {}
    reader = RrdReader(Path(path))
    for store in reader.recordings():
        name = store.recording_id
        temporal: dict[str, dict[str, list]] = {}
        for chunk in reader.stream(store=store).to_chunks():
            batch = chunk.to_record_batch()
            if chunk.is_static:
                if "RecordingInfo:name" in batch.schema.names:
                    name = str(batch.column("RecordingInfo:name").to_pylist()[-1][0])
                continue
            add_columns(temporal.setdefault(chunk.entity_path, {}), batch)
        sort_by_time(temporal)
        runs[name] = temporal
    return runs


# ------------------------------------------------------------------------------- compare


@dataclass(frozen=True)
class ComparePlan:
    """Everything checked before anything runs."""

    scene: Scene
    overrides: Overrides
    t_from: float  # [s] as given
    k_from: int  # the tick B's overrides come before
    total_s: float  # [s] the run's length
    n_steps: int
    sim_a: Simulation  # run A, built to check the overrides (on a throwaway attractor set)


def plan_compare(
    scene_arg: str | Path, sets: Sequence[str], t_from: float, duration: float | None
) -> ComparePlan:
    """Load the scene and check every input (``ValueError``/``SceneError`` naming the field):
    the duration, ``--from``, and every override, applied to a throwaway attractor set of
    the scene."""
    scene = load_scene(resolve_scene(scene_arg))
    probe = simulation_from_scene(scene)
    dt = float(probe.model.opt.timestep)
    total, n_steps = run_steps(scene, duration, dt)
    k_from = from_tick(float(t_from), total, dt)
    overrides = parse_overrides(sets)
    assert probe.attractor_factory is not None  # a scene's simulation has one
    try:
        apply_overrides(probe.attractor_factory(), overrides, probe.robot.joint_names)
    except ValidationError as exc:
        raise ValueError(f"--set {exc}") from None
    return ComparePlan(scene, overrides, float(t_from), k_from, total, n_steps, probe)


def run_compare(
    scene_arg: str | Path,
    out_dir: Path,
    sets: Sequence[str] = (),
    t_from: float = 0.0,
    duration: float | None = None,
    progress: bool = True,
    rate_hz: float = 100.0,
) -> dict[str, Any]:
    """Run A and B in lockstep; write ``compare.json``, ``compare.png`` and ``recording.rrd``
    into ``out_dir``. Every input is checked before anything runs (a ``ValueError`` naming
    the field or flag). Returns what ``compare.json`` holds. Interrupted (a
    ``KeyboardInterrupt``: Ctrl-C, or a signal under
    :func:`wbmc.app.interrupted.interrupt_on_signals`) it stops the merge's child and removes
    every file it had not finished (:func:`unfinished_files`) before the interrupt goes on."""
    check_log_rate(rate_hz)
    plan = plan_compare(scene_arg, sets, t_from, duration)
    out_dir = output_dir(out_dir, create=True)
    sims = [plan.sim_a, simulation_from_scene(plan.scene)]
    joint = focus_joint(plan.scene, sims[0].robot)
    parts = [out_dir / f"{label}{PART_SUFFIX}" for label in RUN_LABELS]
    runs: list[CompareRun] = []
    try:
        for label, sim, part in zip(RUN_LABELS, sims, parts, strict=True):
            recorder = _recorder(sim, label, joint, rate_hz, part)
            trace = Trace(sim.robot.joint_names, rate_hz=200.0)
            runs.append(CompareRun(label, sim, trace, recorder))
        return _compare(plan, runs, joint, parts, out_dir, progress)
    except KeyboardInterrupt:  # a signal (wbmc.app.interrupted): nothing unfinished is left
        for run in runs:
            run.recorder.close(timeout=5.0)
        for path in unfinished_files(out_dir):
            path.unlink(missing_ok=True)
        raise


def unfinished_files(out_dir: Path) -> list[Path]:
    """What a run of ``wbmc compare`` writes before it is done (each run's recording, the
    merge, the figure and ``compare.json`` before their rename)."""
    return sorted(Path(out_dir).glob(f"*{PART_SUFFIX}")) + [
        Path(out_dir) / f"compare.part{ext}" for ext in (".png", ".json")
    ]


def _compare(
    plan: ComparePlan, runs: list[CompareRun], joint: str, parts: list[Path], out_dir: Path,
    progress: bool,
) -> dict[str, Any]:  # fmt: skip
    """The lockstep run, the merge and the files; each file is written under a ``.part`` name
    and renamed once complete (``compare.json`` last: its presence means the run finished)."""
    from wbmc.app.compare_figure import compare_figure

    run_a, run_b = runs
    diff = Difference()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=plan.n_steps, unit="ms", desc=f"{plan.scene.name} A|B", leave=False)
    complete: list[bool] = []
    applied_at: float | None = None  # [s] the sim time B took the overrides
    try:
        for k in range(plan.n_steps):
            if k == plan.k_from and run_b.running:
                apply_overrides(run_b.sim.attractors, plan.overrides, run_b.sim.robot.joint_names)
                applied_at = run_b.sim.time
            stepped_a, stepped_b = run_a.step(), run_b.step()
            if stepped_a and stepped_b:
                diff.add(run_a.sim, run_b.sim)
            if not (run_a.running or run_b.running):
                break
            if bar is not None and k % 50 == 49:
                bar.update(50)
    finally:
        if bar is not None:
            bar.close()
        complete = [run.recorder.close(timeout=30.0) for run in runs]
    join_rrd(parts, out_dir / "recording.rrd")
    result = compare_result(plan, runs, complete, diff, joint, applied_at)
    figure = compare_figure(
        run_a.trace.arrays(),
        run_b.trace.arrays(),
        run_a.sim.robot.joint_names,
        joint,
        out_dir / "compare.part.png",
        t_from=plan.t_from,
        title=textwrap.fill(
            f"{plan.scene.name}: A as written; B from {plan.t_from:g} s with "
            f"{override_text(plan.overrides)}",
            110,
        ),
    )
    figure.replace(out_dir / "compare.png")
    summary = out_dir / "compare.part.json"
    summary.write_text(json.dumps(result, indent=2) + "\n")
    summary.replace(out_dir / "compare.json")
    return result


def override_text(overrides: Overrides) -> str:
    """``mom_j.weight=0, min_eff.gain=0.2`` (``none`` without overrides)."""
    items = [f"{n}.{f}={v!r}" for n, fields in overrides.items() for f, v in fields.items()]
    return ", ".join(items) or "none"


def compare_result(
    plan: ComparePlan, runs: Sequence[CompareRun], complete: Sequence[bool], diff: Difference,
    joint: str, applied_at: float | None,
) -> dict[str, Any]:  # fmt: skip
    """What ``compare.json`` holds."""
    out: dict[str, Any] = {"scene": plan.scene.name}
    for run, done in zip(runs, complete, strict=True):
        sim = run.sim
        metrics = run_metrics(sim, run.trace.arrays(), run.wall_s, joint)
        metrics["tick"] = sim.controller.tick_name
        metrics["rerun_rows_dropped"] = run.recorder.rows_dropped
        metrics["recording_complete"] = bool(done)
        out[run.label.lower()] = metrics
    out.update(
        {
            "max_abs_q_diff_rad": float(diff.max_abs_rad),
            "first_difference_s": None if diff.first_s is None else round(diff.first_s, 6),
            "from_s": plan.t_from,
            "from_tick": plan.k_from,
            "applied_at_s": None if applied_at is None else round(applied_at, 6),
            "duration_s": plan.total_s,
            "compared_ticks": diff.ticks,
            "compared_until_s": round(diff.last_s, 6),
            "overrides": plan.overrides,
        }
    )
    return out
