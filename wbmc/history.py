"""The loop's history: the last minute of simulated time, any tick restorable bit for bit.

A :class:`Moment` is everything a :class:`~wbmc.sim.Simulation` needs to go on exactly as it
did from one tick: MuJoCo's integration state (``mjSTATE_INTEGRATION``), the plant's memory
(pushes and known forces in progress, scene events still to come, the contact estimator's
touch memory, the status), the controller's (timed holds, whether the WBMC has started, each
attractor's parameter values and :func:`~wbmc.attractors.base.runtime` memory, the compiled
attractors' memory: FootLanding's touchdown poses) and the settings in force (the attractor
objects and their values).

MuJoCo's state is taken *before* the tick's ``mj_step`` and restored by stepping it again: a
step leaves ``MjData``'s derived quantities (contacts, touch sensors, site poses) at the state
it started from, and the next tick's contact estimate reads them, so re-running that
``mj_step`` (a pure function of the integration state) rebuilds them exactly.

:class:`History` keeps a moment every :data:`EVERY_TICKS` ticks and one after each change of
the settings between two ticks (a request from the UI), for :data:`HISTORY_S` of simulated
time. To show tick ``k`` it restores the last moment before ``k`` and steps on: no input
arrives between two moments, so the steps repeat the original ones exactly (the loop is
deterministic). Stepping on from a restored moment is a branch: the moments after it are
dropped at the first new one. A change of settings while the past is on show keeps them too: it
waits (:attr:`History.pending`) and the branch starts with it; showing another moment drops it
(that moment's settings are shown).

Memory (:attr:`Moment.nbytes`, checked against tracemalloc in tests/test_history.py): a COMAN
moment is 5.8 KB on push_recovery, stand and push_step alike (the compiled tick's memory, the
stepping's included, is a fixed-size vector; the MuJoCo state 2.5 KB); 60 s at 1 kHz with a
moment every 10 ticks is 6 000 moments, 35 MB (one robot), plus one moment per settings change.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import sys
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from wbmc.attractors.base import Attractor
from wbmc.controller import Hold
from wbmc.snapshot import AttractorViews

if TYPE_CHECKING:
    from wbmc.sim import SimStatus, Simulation, StepResult

HISTORY_S = 60.0  # [s] of simulated time kept (at least)
EVERY_TICKS = 10  # a moment every this many ticks (10 ms at COMAN's 1 ms step)
MAX_MOMENTS = 20_000  # a bound on memory whatever the request rate (~120-165 MB for COMAN)
STATE_SPEC = int(mujoco.mjtState.mjSTATE_INTEGRATION)

_RUNTIME: dict[type, tuple[str, ...]] = {}  # each attractor class's runtime field names
_MISSING = (None, -1, None)  # an attractor the moments' cache has not seen


def _runtime_fields(cls: type) -> tuple[str, ...]:
    found = _RUNTIME.get(cls)
    if found is None:
        found = tuple(
            f.name
            for f in dataclasses.fields(cls)
            if f.metadata.get("runtime") and not f.metadata.get("cache")
        )
        _RUNTIME[cls] = found
    return found


def _copied(value: Any) -> Any:
    return dict(value) if isinstance(value, dict) else value  # a joint table is mutable


_IMMUTABLE = (int, float, bool, str, bytes, type(None), np.generic)


def _deep(value: Any) -> Any:
    """``copy.deepcopy(value)`` for the runtime memories' plain shapes (dicts, tuples and
    lists of arrays and scalars), several times faster; anything else through deepcopy. (No
    sharing between entries is kept: the memories hold none.)"""
    kind = type(value)
    if kind is np.ndarray:
        return value.copy()
    if kind is dict:
        return {k: _deep(v) for k, v in value.items()}
    if kind is tuple:
        return tuple([_deep(v) for v in value])
    if kind is list:
        return [_deep(v) for v in value]
    if isinstance(value, _IMMUTABLE):
        return value
    return copy.deepcopy(value)


@dataclass(frozen=True)
class AttractorMemory:
    """One attractor's parameters (as stored: floats, read-only arrays, copied joint tables)
    and its runtime memory (deep copies)."""

    fields: dict[str, Any]
    runtime: dict[str, Any]

    @classmethod
    def of(cls, a: Attractor, cache: dict[int, tuple]) -> AttractorMemory:
        held, version, shared = cache.get(id(a), _MISSING)
        tables = type(a).table_params()  # (edited in place: no new version)
        same = held is a and version == a.version  # shared between moments while unchanged
        if not same or (tables and any(a.__dict__[t] != shared.fields[t] for t in tables)):
            fields = {p.name: _copied(a.__dict__[p.name]) for p in a.params()}
            if a.per_site:
                fields["site"] = a.__dict__.get("site", "")
            shared = cls(fields, {})
            cache[id(a)] = (a, a.version, shared)
        names = _runtime_fields(type(a))
        if not names:  # no memory between ticks: the one object serves every moment
            return shared
        return cls(shared.fields, {name: _deep(a.__dict__[name]) for name in names})

    def apply(self, a: Attractor) -> None:
        for name, value in self.fields.items():
            a._keep(name, _copied(value))
        for name, value in self.runtime.items():
            a._keep(name, _deep(value))
        a._bump()  # the compiled tick repacks it


@dataclass(frozen=True)
class Moment:
    """A simulation's full state after tick ``tick`` (see the module docstring).

    Attributes:
        tick: ticks since the reset; time: sim time [s].
        mj_state: MuJoCo's integration state before the tick's step (``restep``), or now
            (the start, before any step).
        settings: the attractors' identity and parameter values, holds, known forces and
            pushes (what a request can change), to tell a change of settings.
    """

    tick: int
    time: float
    mj_state: np.ndarray
    restep: bool
    pushes: tuple
    known_forces: tuple
    pushed_last_tick: bool
    status: SimStatus
    last_contacts: tuple[str, ...]
    last_time: float
    pending: tuple
    touch: tuple[tuple[float, ...], tuple[float, ...]] | None
    attractors: tuple[Attractor, ...]
    attractor_memory: tuple[AttractorMemory, ...]
    holds: tuple[Hold, ...]
    q_hold: np.ndarray
    wbmc_on: bool
    wbmc_start: float
    compiled: tuple[np.ndarray, ...] | None
    realism: tuple = ()  # the actuator and sensor models' state (wbmc.realism)

    @functools.cached_property  # (computed once: when kept and again when dropped)
    def nbytes(self) -> int:
        """What Python allocates for the moment [bytes], as tracemalloc measures it
        (tests/test_history.py): its arrays, the attractors' runtime memory (deep copies:
        tracemalloc sees 1.42 times their objects' sizes), the touch memory, and a share for
        the moment's own objects (140 B) and per attractor (98 B)."""
        arrays = sum(map(sys.getsizeof, (self.mj_state, self.q_hold)))
        bases = {}  # the compiled memories: views of one array (its data counted once)
        for c in self.compiled or ():
            if c.size:
                arrays += sys.getsizeof(c)
                if c.base is not None:
                    bases[id(c.base)] = c.base
        arrays += sum(map(sys.getsizeof, bases.values()))
        runtime = sum(_deep_size(m.runtime) for m in self.attractor_memory if m.runtime)
        fixed = 140 + 98 * len(self.attractors)
        return int(arrays + 1.42 * runtime + _deep_size(self.touch) + fixed)


def _deep_size(value: Any) -> int:
    """``sys.getsizeof`` of ``value`` and what it holds (containers, arrays, floats), each
    object once; strings, ints and None are left out (interned or shared)."""
    seen: set[int] = set()
    todo, total = [value], 0
    while todo:
        v = todo.pop()
        if v is None or isinstance(v, (str, int)) or id(v) in seen:
            continue
        seen.add(id(v))
        total += sys.getsizeof(v)
        if isinstance(v, dict):
            todo.extend(v.values())
        elif isinstance(v, (list, tuple, set, frozenset)):
            todo.extend(v)
    return total


_EMPTY = np.zeros(0)


def _shared_empty(vectors: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """The compiled slots' memories, one shared empty array for the memoryless ones."""
    return tuple(v if v.size else _EMPTY for v in vectors)


def settings_key(sim: Simulation) -> tuple:
    """What a request may change, cheaply compared: the attractors (objects, versions, joint
    tables), holds, pushes, known forces, the WBMC start, the status and the realism knobs."""
    ctrl = sim.controller
    tables = tuple(
        tuple(sorted(v.items())) for a in ctrl.attractors for name in type(a).table_params()
        if (v := a.__dict__[name])
    )  # fmt: skip
    return (
        tuple([(id(a), a.version) for a in ctrl.attractors]),
        tables,
        tuple(map(id, ctrl.holds)),
        tuple(map(id, sim.pushes)),
        tuple(map(id, sim.known_forces)),
        ctrl.wbmc_start,
        id(sim.status),
        sim.realism.settings,  # (a frozen dataclass: compared by value)
    )


def capture(
    sim: Simulation,
    tick: int,
    cache: dict[int, tuple] | None = None,
) -> Moment:
    """The simulation's moment now, after ``tick`` ticks (in the loop thread)."""
    ctrl = sim.controller
    pre = sim.pre_step_state
    restep = tick > 0 and pre is not None
    if restep:
        state = pre.copy()
    else:
        state = np.empty(mujoco.mj_stateSize(sim.model, STATE_SPEC))
        mujoco.mj_getState(sim.model, sim.data, state, STATE_SPEC)
    est = sim.contacts
    touch = None
    if hasattr(est, "_last_touch"):
        touch = (tuple(est._last_touch), tuple(est._touch_z))
    cache = {} if cache is None else cache
    return Moment(
        tick=tick,
        time=sim.time,
        mj_state=state,
        restep=restep,
        pushes=tuple(sim.pushes),
        known_forces=tuple(sim.known_forces),
        pushed_last_tick=sim._pushed_last_tick,
        status=sim.status,
        last_contacts=sim.last_contacts,
        last_time=sim._last_time,
        pending=tuple(sim.pending),
        touch=touch,
        attractors=tuple(ctrl.attractors),
        attractor_memory=tuple(AttractorMemory.of(a, cache) for a in ctrl.attractors),
        holds=tuple(Hold(dict(h.angles), h.until) for h in ctrl.holds),
        q_hold=ctrl.q_hold.copy(),
        wbmc_on=ctrl.wbmc_on,
        wbmc_start=ctrl.wbmc_start,
        compiled=_shared_empty(ctrl.compiled.memory()) if ctrl.compiled is not None else None,
        realism=sim.realism.memory(),
    )


def restore(sim: Simulation, m: Moment, attractors: list[Attractor] | None = None) -> None:
    """Put ``sim`` in moment ``m`` exactly (in the loop thread). ``attractors``: the objects to
    give ``m``'s values and memory to (a twin's own copies), default ``m``'s own."""
    mujoco.mj_setState(sim.model, sim.data, m.mj_state, STATE_SPEC)
    if m.restep:
        mujoco.mj_step(sim.model, sim.data)
    else:
        mujoco.mj_forward(sim.model, sim.data)
    restore_memory(sim, m, attractors)


def restore_memory(sim: Simulation, m: Moment, attractors: list[Attractor] | None = None) -> None:
    """``m``'s memory and settings, MuJoCo's state left alone (it is ``m``'s already)."""
    sim.pre_step_state = m.mj_state.copy() if m.restep else None
    sim.pushes = list(m.pushes)
    sim.known_forces = list(m.known_forces)
    sim._pushed_last_tick = m.pushed_last_tick
    sim.status = m.status
    sim.last_contacts = m.last_contacts
    sim._last_time = m.last_time
    sim.pending = list(m.pending)
    if m.touch is not None:
        sim.contacts._last_touch = list(m.touch[0])
        sim.contacts._touch_z = list(m.touch[1])
    sim.realism.set_memory(m.realism)
    ctrl = sim.controller
    objects = list(m.attractors) if attractors is None else list(attractors)
    for a, memory in zip(objects, m.attractor_memory, strict=True):
        memory.apply(a)
    ctrl.attractors = objects
    ctrl.holds = [Hold(dict(h.angles), h.until) for h in m.holds]
    ctrl.q_hold = m.q_hold.copy()
    ctrl.wbmc_on = m.wbmc_on
    ctrl.wbmc_start = m.wbmc_start
    if ctrl.compiled is not None and m.compiled is not None:
        ctrl.compiled.sync(ctrl.attractors)  # the slots first: packing keeps the memory
        if m.compiled:
            ctrl.compiled.set_memory(m.compiled)
        else:  # taken before the slots were built (before the first tick): none yet
            ctrl.compiled.reset()


class History:
    """The moments of one simulation since its reset, the last :data:`HISTORY_S` kept (see
    the module docstring). The loop thread only.

    Args:
        span_s: simulated time kept [s]; every: ticks between two moments.
    """

    def __init__(self, span_s: float = HISTORY_S, every: int = EVERY_TICKS) -> None:
        self.span_s = float(span_s)
        self.every = int(every)
        self.moments: deque[Moment] = deque()
        self.tick = 0  # the simulation's tick now
        self._key: tuple = ()
        self._cache: dict[int, tuple] = {}
        self.nbytes = 0
        self._waiting: tuple[Moment, tuple] | None = None  # a change made in the past

    def __len__(self) -> int:
        return len(self.moments)

    @property
    def span(self) -> tuple[float, float]:
        """The sim times [s] of the first and last moments kept ((0, 0) when empty)."""
        if not self.moments:
            return (0.0, 0.0)
        return (self.moments[0].time, self.moments[-1].time)

    @property
    def at_end(self) -> bool:
        """Whether the simulation is at the newest moment (not showing the past)."""
        return not self.moments or self.moments[-1].tick <= self.tick

    @property
    def pending(self) -> bool:
        """Whether settings changed while the past is on show wait for the branch."""
        return self._waiting is not None

    def start(self, sim: Simulation) -> None:
        """After a reset (or a new simulation): the history starts at this moment."""
        self._waiting = None
        self.moments.clear()
        self.nbytes = 0
        self.tick = 0
        self._cache.clear()
        self._append(capture(sim, 0, self._cache), settings_key(sim))

    def adopt(self, sim: Simulation, tick: int) -> None:
        """A history starting at ``sim``'s moment now, counted from ``tick`` (a twin made from
        another simulation's tick)."""
        self.start(sim)
        self.tick = tick
        m = self.moments[0]
        self.moments[0] = dataclasses.replace(m, tick=tick)

    def after_step(self, sim: Simulation) -> None:
        """One tick done: a moment every ``every`` ticks (a tick from a moment of the past
        drops the moments after it: a branch)."""
        self.after_steps(sim, 1)

    def after_steps(self, sim: Simulation, ticks: int) -> None:
        """``ticks`` ticks done at once (:meth:`Simulation.advance`), no moment due before
        the last: what as many :meth:`after_step` calls do."""
        self._branch()
        self.tick += ticks
        if self.tick % self.every == 0:
            self._append(capture(sim, self.tick, self._cache), settings_key(sim))

    def after_requests(self, sim: Simulation) -> None:
        """Requests ran between two ticks: a moment if they changed the settings. With the
        past on show the newer moments are kept: the moment waits (:attr:`pending`) for the
        next tick, the branch (until then it is the latest change, or none when the settings
        are the shown moment's again)."""
        key = settings_key(sim)
        if not self.at_end:
            self._waiting = (
                None if key == self._key else (capture(sim, self.tick, self._cache), key)
            )
        elif key != self._key:
            self._append(capture(sim, self.tick, self._cache), key)

    def _branch(self) -> None:
        """Going on from tick ``tick``: the moments after it are another future, dropped (and
        a change of settings waiting for the branch is kept)."""
        while self.moments and self.moments[-1].tick > self.tick:
            self.nbytes -= self.moments.pop().nbytes
        if self._waiting is not None:
            self._append(*self._waiting)
            self._waiting = None

    def _append(self, m: Moment, key: tuple) -> None:
        """Keep ``m`` (``key``: the settings it holds, :func:`settings_key`)."""
        self.moments.append(m)
        self.nbytes += m.nbytes
        self._key = key
        while len(self.moments) > 2 and (
            m.time - self.moments[1].time >= self.span_s or len(self.moments) > MAX_MOMENTS
        ):
            self.nbytes -= self.moments.popleft().nbytes

    def nearest_tick(self, t: float, dt: float) -> int:
        """The kept tick nearest sim time ``t`` [s] (clamped to the span)."""
        if not self.moments:
            return 0
        first, last = self.moments[0].tick, self.moments[-1].tick
        base = self.moments[0].tick - round(self.moments[0].time / dt)
        return int(min(last, max(first, base + round(t / dt))))

    def seek(
        self,
        sim: Simulation,
        tick: int,
        step: Callable[[], StepResult | None],
    ) -> StepResult | None:
        """Put ``sim`` at tick ``tick`` (within the span): restore the last moment before it
        and ``step`` on, taking each moment's settings at its tick. Returns the last tick's
        result (None when ``tick`` is the first moment's). The moments are kept."""
        moments = self.moments
        if not moments:
            return None
        tick = int(min(moments[-1].tick, max(moments[0].tick, tick)))
        i = self._last_index_before(tick)
        restore(sim, moments[i])
        at = moments[i].tick
        result: StepResult | None = None
        j = i + 1
        while at < tick:
            result = step()
            at += 1
            if result is None:
                break
            while j < len(moments) and moments[j].tick <= at:
                if moments[j].tick == at:
                    restore_memory(sim, moments[j])
                j += 1
        self.tick = at
        self._key = settings_key(sim)
        self._waiting = None  # the moment's own settings are shown
        return result

    def _last_index_before(self, tick: int) -> int:
        """The index of the last moment with a tick before ``tick`` (the first moment's when
        none is before it)."""
        lo, hi = 0, len(self.moments)  # bisect on the ticks (a deque indexes in O(n/64))
        ticks = self.moments
        while lo < hi:
            mid = (lo + hi) // 2
            if ticks[mid].tick < tick:
                lo = mid + 1
            else:
                hi = mid
        return max(0, lo - 1)


class Twin:
    """Robot B of a comparison: its simulation, history and last tick (the loop thread)."""

    def __init__(
        self, sim: Simulation, tick: int, history_s: float, every: int = EVERY_TICKS
    ) -> None:
        self.sim = sim
        self.history = History(history_s, every)
        self.history.adopt(sim, tick)
        self.last: StepResult | None = None
        self.views = AttractorViews()  # its snapshot's attractor views

    @classmethod
    def of(cls, sim: Simulation, history: History, last: StepResult | None) -> Twin:
        """B as a copy of ``sim`` in its moment now (tick ``history.tick``)."""
        b = cls(twin(sim, history.tick), history.tick, history.span_s, history.every)
        b.last = last
        return b

    def seek(self, tick: int) -> None:
        """B at tick ``tick`` of its history (clamped to what it keeps)."""
        self.last = self.history.seek(self.sim, tick, self.sim.step)


def twin(sim: Simulation, tick: int = 0) -> Simulation:
    """A second simulation of the same robot and scene in ``sim``'s moment now, with copies
    of its attractors (their values and memory): it goes on exactly as ``sim`` would under
    the same inputs (robot B of a comparison)."""
    from wbmc.controller import WbmcController
    from wbmc.sim import Simulation

    ctrl = sim.controller
    attractors = [copy.deepcopy(a) for a in ctrl.attractors]
    controller = WbmcController(
        ctrl.robot,  # (with realism's model error, the controller's own model)
        attractors,
        wbmc_joints=ctrl.wbmc_joints,
        wbmc_start=ctrl.wbmc_start,
        hold=ctrl.hold,
        gc_method=ctrl.gc_method,
        tick=ctrl.tick,
    )
    controller.driven = ctrl.driven.copy()
    controller.all_driven = ctrl.all_driven
    other = Simulation(
        sim.robot,
        keyframe=sim.keyframe,
        initial_q=sim.initial_q,
        base_height=sim.base_height,
        attractor_factory=sim.attractor_factory,
        events=sim.events,
        controller=controller,
        scene=sim.scene,
        realism=sim.realism.settings,
    )
    other.fall_height = sim.fall_height
    restore(other, capture(sim, tick), attractors)
    return other
