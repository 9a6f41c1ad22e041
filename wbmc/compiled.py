"""The compiled tick: the whole WBMC tick (Eqs. 1-16) in one C++ call (``cpp/``, module
``_wbmc_tick``), with the Python tick (:mod:`wbmc.state`, :mod:`wbmc.attractors`) as its
readable reference, tested equal to it (tests/test_compiled.py).

One call per tick: MuJoCo's state to pinocchio coordinates, one CRBA pass (M, Jacobians, the
centroidal map), the contact Jacobians, Eq. 3's projection (and the locked-joint variant),
every compiled attractor, Eq. 1 and the actuator limits, with the GIL released. Parameters
reach C++ only when an attractor changed (its :attr:`version`, bumped by every assignment; a
``{joint: value}`` table is compared, as it can change in place).
An attractor with no C++ twin (:meth:`Attractor.compiled_params` returns None, e.g. a one-file
attractor of a user) is computed in Python on a full :class:`~wbmc.state.RobotState` and added;
an attractor that limits the total (the swing foot's stance-sole clip) then runs in Python too,
its limit coming after every torque.

:func:`tick_status` says which tick runs and, when it is the Python one, why and how to get the
compiled one.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from wbmc.attractors.attractor_set import AttractorSet, as_set, overrides
from wbmc.attractors.base import assignments
from wbmc.model import Robot
from wbmc.state import RobotState, Workspace

if TYPE_CHECKING:
    from wbmc.attractors.base import Attractor

try:  # built by `pip install -e .` when a C++ compiler is present (CMakeLists.txt)
    import _wbmc_tick

    IMPORT_ERROR: str | None = None
except ImportError as exc:  # pragma: no cover - depends on the install
    _wbmc_tick = None
    IMPORT_ERROR = str(exc)

HOW_TO_BUILD = "install a C++ compiler (e.g. `apt-get install g++`) and rerun `pip install -e .`"
TICK_ENV = "WBMC_TICK"  # "python" forces the Python tick, "compiled" requires the compiled one
TICKS = ("auto", "compiled", "python")


def available() -> bool:
    """Whether the compiled tick is installed."""
    return _wbmc_tick is not None


def compiled_kinds() -> tuple[str, ...]:
    """The attractor kinds with a C++ twin (cpp/controller.hpp's table), empty when the
    compiled tick is not installed."""
    return tuple(_wbmc_tick.kinds()) if _wbmc_tick is not None else ()


def tick_status(tick: str = "auto", gc_method: str = "eq3") -> str:
    """One line: which tick a controller built now would run, and when it is the Python one,
    why (and how to get the compiled one)."""
    use, why = tick_choice(tick, gc_method)
    return "compiled (C++, cpp/)" if use else f"python ({why})"


@dataclass
class CompiledRobot:
    """What the C++ side needs of the model: the pinocchio model as arrays, and site indices."""

    robot: Robot
    sites: tuple[str, ...] = ()
    total_mass: float = 0.0

    def __post_init__(self) -> None:
        model = self.robot.pin
        self.sites = tuple(f.name for f in model.frames if f.type == pin.FrameType.OP_FRAME)
        self.total_mass = self.robot.total_mass
        self._site_index = {s: i for i, s in enumerate(self.sites)}
        self._masks: dict[tuple[str, ...], int] = {}

    def site_index(self, name: str) -> int:
        try:
            return self._site_index[name]
        except KeyError:
            raise ValueError(f"unknown site {name!r}; the model's sites are {self.sites}") from None

    def mask(self, sites: Sequence[str]) -> int:
        """The bit mask of a set of sites (cached per tuple)."""
        key = tuple(sites)
        found = self._masks.get(key)
        if found is None:
            found = 0
            for s in key:
                found |= 1 << self.site_index(s)
            self._masks[key] = found
        return found

    def build(self) -> object:
        """The C++ controller for this model."""
        m = self.robot.pin
        joints = range(1, m.njoints)
        homog = np.array([m.jointPlacements[j].homogeneous for j in joints])
        axes = np.zeros((len(joints), 3))
        for k, j in enumerate(joints):
            jm = m.joints[j]
            if jm.shortname() == "JointModelRevoluteUnaligned":
                axes[k] = jm.extract().axis
        frames = [f for f in m.frames if f.type == pin.FrameType.OP_FRAME]
        return _wbmc_tick.Controller(
            [m.joints[j].shortname() for j in joints],
            [int(m.parents[j]) for j in joints],
            np.ascontiguousarray(homog),
            axes,
            np.array([m.inertias[j].mass for j in joints]),
            np.array([m.inertias[j].lever for j in joints]),
            np.array([m.inertias[j].inertia for j in joints]),
            np.array(m.armature, dtype=float),
            [int(f.parentJoint) for f in frames],
            np.ascontiguousarray(np.array([f.placement.homogeneous for f in frames])),
            np.array(self.robot.tau_limit, dtype=float),
        )


class CompiledState:
    """The part of a tick's state the compiled tick hands back (what plots and measures read),
    under the same names as :class:`~wbmc.state.RobotState`'s fields, as views of the one
    buffer the C++ call wrote. Anything else a RobotState has (``jc``, ``p``,
    ``frame_jacobian()`` ...) is computed on first use by the Python reference
    (:meth:`full`), off the hot path: for analysis code and tests."""

    __slots__ = (
        "robot", "buffer", "contacts", "touching", "tau_gc", "time", "locked", "workspace",
        "_full",
    )  # fmt: skip
    gc_method = "eq3"

    def __init__(
        self,
        robot: Robot,
        buffer: np.ndarray,
        contacts: tuple[str, ...],
        touching: tuple[str, ...],
        tau_gc: np.ndarray,
        time: float = 0.0,
        locked: np.ndarray | None = None,
        workspace: Workspace | None = None,
    ) -> None:
        self.robot = robot
        self.buffer = buffer  # [q (nq), v (nv), hg (6), com (3), M (nv x nv)]
        self.contacts = contacts
        self.touching = touching
        self.tau_gc = tau_gc
        self.time = time
        self.locked = locked
        self.workspace = workspace
        self._full: RobotState | None = None

    @property
    def q(self) -> np.ndarray:
        return self.buffer[: self.robot.pin.nq]

    @property
    def v(self) -> np.ndarray:
        nq = self.robot.pin.nq
        return self.buffer[nq : nq + self.robot.nv]

    @property
    def hg(self) -> np.ndarray:
        start = self.robot.pin.nq + self.robot.nv
        return self.buffer[start : start + 6]

    @property
    def com_world(self) -> np.ndarray:
        start = self.robot.pin.nq + self.robot.nv + 6
        return self.buffer[start : start + 3]

    @property
    def mass_matrix(self) -> np.ndarray:
        nv = self.robot.nv
        return self.buffer[self.robot.pin.nq + nv + 9 :].reshape(nv, nv)

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def nv(self) -> int:
        return self.robot.nv

    @property
    def q_joints(self) -> np.ndarray:
        return self.buffer[7 : self.robot.pin.nq]

    @property
    def v_joints(self) -> np.ndarray:
        nq = self.robot.pin.nq
        return self.buffer[nq + 6 : nq + self.robot.nv]

    def full(self) -> RobotState:
        """The complete :class:`~wbmc.state.RobotState` of this tick (Python, computed once)."""
        if self._full is None:
            ws = self.workspace or Workspace(self.robot)
            self._full = RobotState.compute(
                ws,
                self.q,
                self.v,
                self.contacts,
                time=self.time,
                locked=self.locked,
                touching=self.touching,
            )
        return self._full

    def __getattr__(self, name: str) -> object:  # only for names not defined above
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.full(), name)


@dataclass
class _Slot:
    attractor: Attractor
    version: int = -1
    tables: dict[str, dict] = field(default_factory=dict)  # joint-map params, as last packed


_NO_MEMORY = np.zeros(0)  # (shared by the memoryless slots)
_NO_MEMORY.flags.writeable = False


class CompiledTick:
    """The compiled twin of :func:`wbmc.controller.compute_torques` (plus the state terms).

    It mirrors a list of attractors: those with a C++ twin get a slot in the C++ controller,
    the others run in Python. :meth:`sync` (every tick, cheap) rebuilds the slots when the list
    changed and repacks an attractor's parameters when its version moved.
    """

    def __init__(self, robot: Robot) -> None:
        if _wbmc_tick is None:
            raise RuntimeError(f"the compiled tick is not installed: {HOW_TO_BUILD}")
        self.robot = CompiledRobot(robot)
        self.cpp = self.robot.build()
        point = [self.robot.site_index(s) for s in robot.point_contacts]
        self.cpp.set_point_sites(point)  # 3D contacts (point feet); the others are 6D soles
        if robot.floating:  # (a fixed base's state is converted in Python: no free joint)
            self.cpp.set_mujoco_map(
                [int(i) for i in robot.mj_qpos_idx],
                [int(i) for i in robot.mj_dof_idx],
                robot.mj.nq,
                robot.mj.nv,
            )
        nq, nv = robot.pin.nq, robot.nv
        self._state_size = nq + nv + 9 + nv * nv
        self._n = robot.n
        self._rows_shape = (3, robot.n)  # (3 + slots, n): set by _rebuild
        self._bound: tuple[object, object, bool] = (None, None, False)  # (x, xd, mujoco)
        self._ctrl_qpos: object = None  # the qpos of the MjData whose ctrl is bound
        self.wrote_ctrl = False  # the last run_bound() set the bound ctrl
        self.kinds = set(compiled_kinds())
        self._listed: tuple[Attractor, ...] = ()
        self._ids: tuple[int, ...] = ()
        self._synced_set: AttractorSet | None = None  # the set last synced, if one was
        self.compiled_ids: frozenset[int] = frozenset()  # the ids of the slots' attractors
        self._epoch = -1  # assignments() when last synced
        self._tables: list[tuple[int, Attractor, str]] = []  # {joint: value} tables
        self.slots: list[_Slot] = []
        self.python_only: list[Attractor] = []
        self.order: list[tuple[bool, int]] = []  # per listed attractor: (compiled, index)
        self.names: tuple[str, ...] = ()  # the compiled slots' attractor names, in order
        self.timed = False  # a slot reads the tick's time (set_time before each run)
        self.row_index: dict[str, int] = {}  # name -> its row in run()'s output

    def is_compiled(self, a: Attractor) -> bool:
        """Whether an attractor runs in C++: its kind has a twin there (:func:`compiled_kinds`),
        its class declares a compiled form (:func:`declares_compiled`) and, when it asks
        (``compiles_for``), this robot has what its twin needs."""
        if not (type(a).kind in self.kinds and declares_compiled(type(a))):
            return False
        return bool(a.compiles_for(self.robot))  # (a swing foot: soles that are sites)

    def sync(self, attractors: Sequence[Attractor]) -> None:
        """Mirror ``attractors``: slots rebuilt when the list changed, parameters repacked
        for an attractor whose version moved (looked at only when some attractor was assigned
        to) or whose ``{joint: value}`` table changed in place."""
        if attractors is not self._synced_set:  # (a set's members never change: looked at once)
            if tuple(map(id, attractors)) != self._ids:  # the same objects, in the same order
                self._rebuild(attractors)
            self._synced_set = attractors if isinstance(attractors, AttractorSet) else None
        epoch = assignments()
        if epoch != self._epoch:
            for i, slot in enumerate(self.slots):
                if slot.attractor.version != slot.version:
                    self._pack(i, slot)
            self._epoch = epoch
        for i, a, name in self._tables:
            if a.__dict__[name] != self.slots[i].tables[name]:
                self._pack(i, self.slots[i])

    def _rebuild(self, attractors: Sequence[Attractor]) -> None:
        attractors = as_set(attractors)  # bound before packing: MinEff packs JLim's zone
        self.cpp.clear()
        self._listed = tuple(attractors)  # held, so the ids stay theirs
        self._ids = tuple(map(id, attractors))
        self.slots, self.python_only, self.order = [], [], []
        compiled = [self.is_compiled(a) for a in attractors]
        if not all(compiled):  # a limit on the total comes after every attractor's torque:
            compiled = [
                c and not _limits_total(a) for c, a in zip(compiled, attractors, strict=True)
            ]
        for a, is_compiled in zip(attractors, compiled, strict=True):
            if is_compiled:
                self.cpp.add(a.kind)
                self.order.append((True, len(self.slots)))
                self.slots.append(_Slot(a))
            else:
                self.order.append((False, len(self.python_only)))
                self.python_only.append(a)
        self.names = tuple(slot.attractor.name for slot in self.slots)
        self.compiled_ids = frozenset(id(slot.attractor) for slot in self.slots)
        self.timed = any(s.attractor.compiled_reads_time for s in self.slots)
        for i, slot in enumerate(self.slots):  # (a swing foot reads its memory from C++)
            slot.attractor.link_compiled(self, i)
        self._rows_shape = (3 + len(self.slots), self._n)
        self.row_index = {name: 3 + i for i, name in enumerate(self.names)}
        self._tables = [  # (slot, attractor, field) of every {joint: value} table
            (i, slot.attractor, name)
            for i, slot in enumerate(self.slots)
            for name in slot.attractor.table_params()
        ]
        self._epoch = -1

    def _pack(self, index: int, slot: _Slot) -> None:
        a = slot.attractor
        params = a.compiled_params(self.robot)
        self.cpp.set(index, bool(a.enabled), float(a.weight), np.asarray(params, dtype=float))
        slot.version = a.version
        slot.tables = {name: dict(a.__dict__[name]) for j, _, name in self._tables if j == index}

    def reset(self) -> None:
        """Forget every compiled attractor's memory (FootLanding's touchdown poses)."""
        self.cpp.reset()

    def slot_memory(self, slot: int) -> np.ndarray:
        """Compiled slot ``slot``'s memory between ticks (a copy; see :meth:`memory`)."""
        flat, sizes = self.cpp.memory_flat()
        at = sum(sizes[:slot])
        return flat[at : at + sizes[slot]].copy()

    def memory(self) -> tuple[np.ndarray, ...]:
        """Every compiled slot's memory between ticks, in slot order (copies, float64): empty
        for a memoryless attractor; FootLanding's is, per sole, [known (0/1), position (3)
        [m, world], rotation (9, row-major), landed (0/1), where it landed as a support (3)
        [m, world]], zeros for a sole with no touchdown yet.
        :meth:`set_memory` of it restores the next ticks bit for bit."""
        flat, sizes = self.cpp.memory_flat()  # (one new array: 9 small ones cost 8 us)
        out, at = [], 0
        for k in sizes:  # (views of it: its own, made for this call)
            out.append(flat[at : at + k] if k else _NO_MEMORY)
            at += k
        return tuple(out)

    def set_memory(self, mem: Sequence[np.ndarray]) -> None:
        """Restore :meth:`memory`'s vectors (one per compiled slot, of the sizes it gave);
        raises ValueError naming the slot on a wrong count or size, changing nothing."""
        vectors = [np.ascontiguousarray(m, dtype=float).reshape(-1) for m in mem]
        self.cpp.set_memory(vectors)

    def run(
        self,
        x: np.ndarray,
        xd: np.ndarray,
        contacts: tuple[str, ...],
        touching: tuple[str, ...],
        locked: np.ndarray | None,
        active: bool,
        mujoco: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """One C++ call on pinocchio (q, v), or with ``mujoco`` on MuJoCo (qpos, qvel).
        Returns (rows [gc, total, cmd, per slot...] (3+K x n), saturated (n), state
        [q, v, hg (6), com (3), M (nv x nv)], finite)."""
        rows, saturated, state = self.new_outputs()
        lock = _NO_LOCK if locked is None else np.ascontiguousarray(locked, dtype=bool)
        finite = self.cpp.run(
            x,
            xd,
            mujoco,
            self.robot.mask(contacts),
            self.robot.mask(touching),
            lock,
            bool(active),
            rows,
            saturated,
            state,
        )
        return rows, saturated, state, bool(finite)

    def new_outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fresh (rows (3+K x n), saturated (n), state) for one call (handed out with its
        result: never shared with another call)."""
        return (np.empty(self._rows_shape), np.empty(self._n, dtype=bool),
                np.empty(self._state_size))  # fmt: skip

    def run_bound(
        self,
        x: np.ndarray,
        xd: np.ndarray,
        mujoco: bool,
        contacts: tuple[str, ...],
        touching: tuple[str, ...],
        active: bool,
        write_ctrl: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """:meth:`run` with no locked joint, the same results, no array converted per tick:
        ``x``, ``xd`` are bound once (float64 and contiguous, as MjData's own arrays are: no
        copy) and read in C++ at each call while they are the same objects; other arrays go
        through :meth:`run`. ``write_ctrl``: also set the ctrl bound by :meth:`bind_ctrl`
        (``tau_cmd / gear``) on a finite tick, when ``x`` is that MjData's qpos;
        :attr:`wrote_ctrl` says whether it did."""
        bound = self._bound
        if x is not bound[0] or xd is not bound[1] or mujoco != bound[2]:
            if not self._bind(x, xd, mujoco):
                self.wrote_ctrl = False
                return self.run(x, xd, contacts, touching, None, active, mujoco)
        rows, saturated, state = self.new_outputs()
        mask = self.robot.mask
        write = write_ctrl and x is self._ctrl_qpos
        finite = self.cpp.run_bound(
            mask(contacts), mask(touching), bool(active), rows, saturated, state, write
        )
        self.wrote_ctrl = write and finite
        return rows, saturated, state, finite

    def _bind(self, x: np.ndarray, xd: np.ndarray, mujoco: bool) -> bool:
        """Bind (x, xd) for :meth:`run_bound`; False when they cannot be read in place."""
        if mujoco and not self.robot.robot.floating:
            return False
        try:
            self.cpp.bind(x, xd, bool(mujoco))
        except (TypeError, ValueError):  # another dtype, layout or size: run() converts it
            return False
        self._bound = (x, xd, bool(mujoco))
        return True

    def bind_ctrl(self, qpos: np.ndarray, ctrl: np.ndarray, per_nm: np.ndarray) -> bool:
        """Let :meth:`run_bound` write ``ctrl`` (an MjData's, whose qpos is ``qpos``):
        ``ctrl[mj_act_idx] = tau_cmd * per_nm`` (ctrl per N m: 1 / gear), what
        :meth:`wbmc.sim.Simulation.step` does. False when ``ctrl`` cannot be written in place."""
        c = self.robot.robot
        try:
            self.cpp.bind_ctrl(ctrl, [int(i) for i in c.mj_act_idx], [float(g) for g in per_nm])
        except (TypeError, ValueError):
            return False
        self._ctrl_qpos = qpos
        return True


_NO_LOCK = np.zeros(0, dtype=bool)


def sole_sensors(
    sensor_adr: Sequence[int],
    sole_site: Sequence[int],
    min_force: float,
    flat_height: float,
    persist_s: float,
    persist_height: float,
) -> object | None:
    """:class:`wbmc.contacts.SoleContacts`'s update for feet with touch sensors in C++ (the
    same comparisons, the same memory); None when the compiled tick is not installed."""
    if _wbmc_tick is None or len(sensor_adr) > 32:
        return None
    return _wbmc_tick.SoleSensors(
        [int(a) for a in sensor_adr],
        [int(s) for s in sole_site],
        float(min_force),
        float(flat_height),
        float(persist_s),
        float(persist_height),
    )


def health_check(
    qpos: np.ndarray,
    qvel: np.ndarray,
    warnings: np.ndarray,
    reset_warnings: Sequence[int],
    floating: bool,
) -> object | None:
    """The common case of :meth:`wbmc.sim.Simulation.check_health` in C++, bound to one
    MjData's arrays (``qpos``, ``qvel``, ``warning.number``): its ``clearly_ok(t, last_time,
    fall_height, tilt_deg)`` is True when the state is clearly healthy (the Python checks would
    find nothing), else the Python checks decide and word the message. None when the compiled
    tick is not installed or the arrays are not MjData's own (float64, contiguous)."""
    if _wbmc_tick is None:
        return None
    try:
        return _wbmc_tick.HealthCheck(qpos, qvel, warnings, list(reset_warnings), bool(floating))
    except TypeError:  # (not float64 / int32 arrays: no view without a copy)
        return None


def _limits_total(a: Attractor) -> bool:
    """Whether an attractor limits the tick's total (overrides ``limit_total``, as the swing
    foot does): compiled only when every attractor is, the limit then in C++ after them all."""
    return overrides(a, "limit_total")


def declares_compiled(cls: type[Attractor]) -> bool:
    """Whether an attractor class declares a compiled form: it overrides
    :meth:`Attractor.compiled_params` (the packing of its C++ twin's parameters), no lower in
    its MRO than :meth:`~Attractor.torque` or :meth:`~Attractor.generalized_force` (a subclass
    overriding the torque in Python but not the packing runs in Python)."""
    return _defines_last(cls, "compiled_params", ("torque", "generalized_force"))


def _defines_last(cls: type, name: str, rivals: tuple[str, ...]) -> bool:
    """Whether ``name`` is defined at least as low in the MRO as every one of ``rivals``: a
    subclass overriding the torque in Python but not the packing must run in Python."""
    mro = [k for k in cls.__mro__ if k.__name__ != "Attractor" and k is not object]
    where = {
        n: next((i for i, k in enumerate(mro) if n in k.__dict__), len(mro))
        for n in (name, *rivals)
    }
    return where[name] < len(mro) and all(where[name] <= where[r] for r in rivals)


COMPILED_JOINTS = (  # the joint types cpp/types.hpp builds
    "JointModelFreeFlyer", "JointModelRX", "JointModelRY", "JointModelRZ",
    "JointModelRevoluteUnaligned",
)  # fmt: skip


def uncompiled_joints(robot: Robot) -> list[str]:
    """What of the robot the compiled tick does not build, by name: joints of another type
    than a hinge (a slide joint), line soles (:mod:`wbmc.line_soles`)."""
    pm = robot.pin
    joints = [pm.names[j] for j in range(1, pm.njoints) if pm.joints[j].shortname() not in
              COMPILED_JOINTS]  # fmt: skip
    return joints + [f"line sole {s}" for s in getattr(robot, "line_soles", {})]


def tick_choice(tick: str, gc_method: str, uncompiled: Sequence[str] = ()) -> tuple[bool, str]:
    """(use the compiled tick, why not) for a requested tick ``"auto" | "compiled" |
    "python"``, a gravity-compensation method and the robot's joints the compiled tick does
    not build (:func:`uncompiled_joints`)."""
    if tick not in TICKS:
        raise ValueError(f"tick must be one of {TICKS}, got {tick!r}")
    if tick == "python":
        return False, "requested"
    env = os.environ.get(TICK_ENV, "").strip().lower()
    if tick == "auto" and env not in ("", *TICKS):
        raise ValueError(f"{TICK_ENV} must be one of {TICKS}, got {env!r}")
    if tick == "auto" and env == "python":
        return False, f"{TICK_ENV}=python"
    if tick == "auto" and env == "compiled":
        tick = "compiled"
    if _wbmc_tick is None:
        if tick == "compiled":
            raise RuntimeError(f"the compiled tick is not installed: {HOW_TO_BUILD}")
        return False, f"the compiled tick is not installed: {HOW_TO_BUILD}"
    if gc_method != "eq3":
        if tick == "compiled":
            raise ValueError(
                f"the compiled tick implements gc_method 'eq3' only, got {gc_method!r}"
            )
        return False, f"gc_method {gc_method!r} has no compiled form (eq3 has)"
    if uncompiled:
        why = f"the compiled tick builds hinge joints and full soles only, not {list(uncompiled)}"
        if tick == "compiled":
            raise ValueError(why)
        return False, why
    return True, ""
