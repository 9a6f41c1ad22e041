"""The loop step in C++: :meth:`Simulation.step <wbmc.sim.Simulation.step>`'s common tick,
several ticks in one call with the GIL released (``cpp/loop_step.hpp``).

One call does, tick after tick, what the Python step does: the touch sensors' contact estimate,
the compiled tick on MjData's own qpos and qvel, the ctrl write, the pushes in force
(``xfrc_applied``), ``mj_getState`` into the pre-step buffer (the history's), ``mj_step``
through MuJoCo's C API and the health check's common case. The same operations on the same
doubles in the same order: the same trajectory, bit for bit (tests/test_loop_step.py).

It applies while a tick needs nothing of Python (:func:`python_reason` says what does): no
known force, realism's actuator and sensor models off, the compiled tick with every attractor
that is on compiled (one in Python that is off adds nothing), no joint held, the WBMC
started, no attractor releasing a support or limiting the total (a stepping attractor on),
touch sensors on every foot, a floating base. A call stops
before a tick with a scene event due and after a tick that Python must see: the last one
before a history moment, the one an ``on_step`` logger acts on, a fault or a state not clearly
healthy (Python's checks word the status). Else :meth:`Simulation.step` runs, the reference.

:func:`loop_step_status` says whether the loop step can run here and, if not, why.
``WBMC_LOOP_STEP=python`` in the environment turns it off (read when a simulation is made:
:attr:`Simulation.loop_step`).

The loop step's result is built only when read (:func:`last_result`): a decimating logger or
the snapshot. A MuJoCo error in a call raises ``mujoco.FatalError`` as ``mj_step`` does (the
loop then pauses), the call's earlier ticks then not counted by the history.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from wbmc.attractors.base import assignments
from wbmc.compiled import HOW_TO_BUILD, CompiledState, _wbmc_tick, tick_status
from wbmc.controller import ControlOutput, WbmcController
from wbmc.torque_rows import TorqueRows

if TYPE_CHECKING:
    from wbmc.sim import Simulation, StepResult

LOOP_STEP_ENV = "WBMC_LOOP_STEP"  # "python": the Python step always
STOP_DONE, STOP_LOGGED, STOP_FAULT, STOP_HEALTH, STOP_MJ_ERROR = range(5)  # cpp/loop_step.hpp
_NO_FLAGS = np.zeros(0, dtype=bool)
_NO_POINTS = np.zeros((0, 3))
_NEVER_IDLE = (-math.inf, math.inf)  # no logger: no tick is one it acts on


@functools.cache
def library_reason() -> str:
    """Why the loop step cannot run in this process ("" when it can): not built, or MuJoCo's
    library not the one it was built for."""
    if _wbmc_tick is None:
        return f"the compiled tick is not installed: {HOW_TO_BUILD}"
    if not hasattr(_wbmc_tick, "LoopStep"):
        return "built without MuJoCo's headers (the mujoco package's include/); reinstall wbmc"
    libs = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so.*"))
    if not libs:
        return f"no libmujoco.so.* beside {mujoco.__file__}"
    return str(_wbmc_tick.load_mujoco(str(libs[0])))


def loop_step_status() -> str:
    """One line: whether the loop step runs in C++ (when a tick allows it) and if not why."""
    env = os.environ.get(LOOP_STEP_ENV, "").strip().lower()
    if env == "python":
        return f"python ({LOOP_STEP_ENV}=python)"
    why = library_reason()
    return f"python ({why})" if why else "compiled (C++, cpp/loop_step.hpp) for the common tick"


def enabled() -> bool:
    """Whether the loop step may run (built, the right MuJoCo, not turned off)."""
    env = os.environ.get(LOOP_STEP_ENV)
    return (env is None or env.strip().lower() != "python") and not library_reason()


def python_reason(sim: Simulation) -> str:
    """Why the next tick of ``sim`` runs in Python ("" when the loop step may run it)."""
    if not sim.loop_step:
        return "turned off (Simulation.loop_step: WBMC_LOOP_STEP=python, not built, or set so)"
    if sim.known_forces:
        return "a known force"
    if sim.realism.senses or sim.realism.acts:
        return "realism's actuator or sensor models"
    ctrl = sim.controller
    compiled = ctrl.compiled
    if compiled is None:
        return f"the Python tick ({ctrl.tick_reason})"
    if not ctrl.robot.floating:
        return "a fixed base"
    if not ctrl.wbmc_on:
        if not sim.time >= ctrl.wbmc_start:
            return "before the WBMC starts (every joint held)"
        ctrl.wbmc_on = True  # (what the tick does first: WbmcController._tick)
    if ctrl.holds or not ctrl.all_driven:
        return "a joint held"
    compiled.sync(ctrl.attractor_set)
    key = (assignments(), ctrl.attractors)  # (what the attractors' answer depends on)
    found = sim._attractors_reason
    if found is None or found[0] != key[0] or found[1] is not key[1]:
        found = sim._attractors_reason = (*key, _attractors_reason(ctrl))
    if found[2]:
        return found[2]
    if getattr(sim.contacts, "_fast", None) is None:
        return "the feet have no touch sensors (the contact list is read in Python)"
    return ""


def _attractors_reason(ctrl: WbmcController) -> str:
    compiled = ctrl.compiled
    python_only = {id(a) for a in compiled.python_only}
    attractors = ctrl.attractor_set  # a compiled one releases and limits in C++ itself
    for a in attractors.active((*attractors.releasing, *attractors.limiting)):
        if id(a) in python_only:
            return f"{a.name} releases supports or limits the total"
    on = [a.name for a in compiled.python_only if a.enabled and a.weight != 0.0]
    if on:  # (one that is off adds nothing: the compiled total stands, as in the Python step)
        return f"attractors in Python: {on}"
    return ""


class FastStep:
    """One simulation's loop step, bound to its MjData, controller, sensors and health check
    (built again when one of them changes)."""

    def __init__(self, sim: Simulation) -> None:
        if library_reason():
            raise ValueError(library_reason())
        d = sim.data
        _, counts, _, _ = sim._views()  # the health check and the ctrl bound to this data
        sensors = sim.contacts.compiled_sensors(d)
        compiled = sim.controller.compiled
        if sim._fast_health is None or sim._ctrl_tick is None or sensors is None:
            raise ValueError("the health check, ctrl or sensors are not bound in C++")
        robot = compiled.robot
        self.key = (d, compiled.cpp, sensors, sim._fast_health, sim._pre_buf, sim.model)
        bits = [1 << robot.site_index(s) for s in sim.contacts.sites]
        self.cpp = _wbmc_tick.LoopStep(
            sim.model, d, compiled.cpp, sensors, sim._fast_health, bits, sim._pre_buf
        )
        self._outputs: tuple | None = None  # (rows, saturated, state): reused until handed out
        self._pushes: list = []  # the pushes set in C++ (their table, flags and points)
        self._flags = (_NO_FLAGS, _NO_FLAGS, _NO_POINTS)

    def outputs(self, sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The buffers the next call writes the last tick's controller output into."""
        found = self._outputs
        compiled = sim.controller.compiled
        if found is None or found[0].shape != compiled._rows_shape:
            found = self._outputs = (
                np.empty(compiled._rows_shape),
                np.empty(compiled._n, dtype=bool),
                np.empty(compiled._state_size),
            )
            self.cpp.set_outputs(*found)
        return found

    def pushes(self, pushes: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(alive, active, xipos) of the pushes in force, set in C++ for the next call."""
        if pushes or self._pushes:
            k = len(pushes)
            table = np.array([(p.body_id, *p.force_world, p.start, p.duration) for p in pushes])
            flags = (np.ones(k, dtype=bool), np.zeros(k, dtype=bool), np.empty((k, 3)))
            self.cpp.set_pushes(table.reshape(k, 6), *flags)
            self._pushes = list(pushes)
            self._flags = flags
        return self._flags if pushes else (_NO_FLAGS, _NO_FLAGS, _NO_POINTS)


def _bound(sim: Simulation) -> FastStep | None:
    fast = sim._fast_step
    compiled = sim.controller.compiled
    if (fast is not None and fast.key[0] is sim.data and fast.key[1] is compiled.cpp
            and fast.key[3] is sim._fast_health and fast.key[5] is sim.model):  # fmt: skip
        return fast  # (the sensors are the data's while it is the same)
    sim._views()  # (binds the health check and the ctrl to this data)
    key = (sim.data, compiled.cpp, getattr(sim.contacts, "_fast", None), sim._fast_health,
           sim._pre_buf, sim.model)  # fmt: skip
    if fast is None or fast.key != key:
        try:
            fast = FastStep(sim)
        except (TypeError, ValueError) as exc:  # (not MjData's own arrays): Python from now on
            sim.loop_step = False
            sim.loop_step_reason = f"the loop step cannot bind this simulation: {exc}"
            fast = None
        sim._fast_step = fast
    return fast


def advance(
    sim: Simulation, max_ticks: int, idle: tuple[float, float] | None = None, timed: bool = True
) -> tuple[int, bool]:
    """Up to ``max_ticks`` ticks of ``sim`` in one C++ call (see the module docstring):
    (ticks done, whether the last one is one the logger acts on: its time outside ``idle``,
    ``[lo, hi)`` of sim time [s] in which the logger does nothing; None: no logger). 0 ticks:
    the next tick is Python's (:meth:`Simulation.step`), or this one failed (the status says
    so). :meth:`Simulation.last_result` is the last tick's result. ``timed``: the last tick's
    controller time goes to :attr:`Simulation.last_tick_ns` (else it keeps the last timed)."""
    now = sim.data.time
    if max_ticks <= 0 or not sim.status.ok or now != sim._last_time:
        return 0, False
    pending = sim.pending
    if pending and pending[0].t <= now + 1e-9:
        return 0, False  # (the event first, in Python)
    why = sim.loop_step_reason = python_reason(sim)
    if why:
        return 0, False
    fast = _bound(sim)
    if fast is None:
        return 0, False
    event_t = pending[0].t if pending else math.inf
    lo, hi = idle if idle is not None else _NEVER_IDLE
    pushes = sim.pushes
    alive, active, xipos = fast.pushes(pushes)
    rows, saturated, state = fast.outputs(sim)
    ticks, stop, last_time, pushed, good_bits, run_bits, bad_rows, tick_ns, error = fast.cpp.run(
        max_ticks, event_t, lo, hi, now, sim.fall_height, sim.fall_rule.tilt_deg,
        sim._pushed_last_tick, timed,
    )  # fmt: skip
    sim.loop_step_ticks += ticks
    sim._last_time = last_time
    sim._pushed_last_tick = pushed
    if pushes:
        sim.pushes = [p for p, on in zip(pushes, alive.tolist(), strict=True) if on]
    sets_of = sim.contacts.sets_of
    if ticks or stop != STOP_DONE:  # (the estimate of the last tick run, a faulty one's too)
        sim.last_contacts = sets_of(run_bits)[0]
    if ticks or stop == STOP_MJ_ERROR:
        sim.pre_step_state = sim._pre_buf
        if tick_ns >= 0:
            sim.last_tick_ns = tick_ns
    if stop == STOP_MJ_ERROR:  # (as from mujoco.mj_step; the ticks before it are lost)
        raise mujoco.FatalError(error)
    if ticks:  # the last good tick's result, built when asked for (a logger, the snapshot);
        # its controller time is its pre-step state's (mjSTATE_INTEGRATION starts with it)
        contacts, touching = sets_of(good_bits)
        applied = [(xipos[i].copy(), p.force_world.copy())
                   for i, p in enumerate(pushes) if active[i]] if pushes else []  # fmt: skip
        sim._result_of = (fast, rows, saturated, state, contacts, touching, applied,
                          float(sim._pre_buf[0]))  # fmt: skip
    if stop == STOP_FAULT:  # that tick applied nothing (the ticks before it are done)
        _fault(sim, bad_rows)
    elif stop == STOP_HEALTH:
        sim.check_health()  # not clearly healthy: Python's checks decide and word it
    return ticks, stop == STOP_LOGGED


def last_result(sim: Simulation) -> StepResult | None:
    """The result of the last good tick the loop step ran (built on the first call; None
    before any)."""
    from wbmc.sim import StepResult

    made = sim._result_of
    if made is None or isinstance(made, StepResult):
        return made
    fast, rows, saturated, state_buf, contacts, touching, applied, t = made
    fast._outputs = None  # handed out: the next call writes into new buffers
    ctrl = sim.controller
    tau_gc = rows[0]
    state = CompiledState(
        ctrl.robot, state_buf, contacts, touching, tau_gc, t, None, ctrl._analysis_ws
    )
    compiled = ctrl.compiled
    per: Mapping[str, np.ndarray]
    if not compiled.python_only:
        per = TorqueRows(compiled.row_index, rows)
    else:  # WbmcController._compiled_tick's: zeros for the Python attractors (all off)
        per = {}
        for a, (is_compiled, index) in zip(ctrl.attractors, compiled.order, strict=True):
            per[a.name] = rows[3 + index] if is_compiled else np.zeros(ctrl.robot.n)
    out = ControlOutput(tau_gc, per, rows[1], rows[2], saturated, state)
    made = sim._result_of = StepResult(state=state, out=out, pushes=applied)
    return made


def _fault(sim: Simulation, bad_rows: int) -> None:
    """Simulation.step's handling of a non-finite controller output (``bad_rows``: bit r for
    each row r of the C++ output not finite), for a tick of the loop step: the same status and
    message."""
    from wbmc.sim import SimStatus

    names = sim.controller.compiled.names
    bad = [name for i, name in enumerate(names) if (bad_rows >> (3 + i)) & 1]
    culprit = ", ".join(bad) if bad else "gravity compensation"
    fault = (
        f"controller output not finite at t = {sim.time:.3f} s (from {culprit}); "
        "the torques were not applied"
    )
    sim.check_health()  # a state made non-finite from outside says so first
    if sim.status.ok:
        sim.status = SimStatus(diverged=True, message=f"simulation diverged: {fault}")


__all__ = [
    "LOOP_STEP_ENV",
    "advance",
    "library_reason",
    "loop_step_status",
    "python_reason",
    "tick_status",  # (the controller tick's line, beside the loop step's: `wbmc info`)
]
