"""Stepping: when the capture point leaves what the feet in place recover, a swing foot is
carried to a footstep (the paper's conclusion: "a stepping/walking strategy").

Each tick the attractor reads the instantaneous capture point ``xi = c + cd / omega`` (the LIP,
:mod:`wbmc.stepping.steps`). While ``xi`` stays in the support polygon shrunk by ``region_margin``
(and by ``front_margin`` more on the edges that face the way the feet point, weighted by how
squarely: :func:`~wbmc.stepping.steps.edge_margins`; in front a push rolls the feet onto their
toes before the capture point reaches the edge), it does nothing (no torque, no limit, no
step: a scene with it on runs bit for bit as without it). When it leaves, and a step would
catch at least ``min_gain`` farther than the feet in place
(:func:`wbmc.stepping.steps.step_gain`; no step does in a sideways push, and taking one there
only removes the foot the ankle and hip strategies push on), a step is chosen
(:func:`wbmc.stepping.steps.choose_step`: the foot whose step catches the most, where: the
capture point predicted at touchdown plus ``step_margin``, limited by reach, width and step
time). From the next tick the swing sole is released from the contact
set (:meth:`~wbmc.attractors.base.Attractor.released_sites`) and an end effector on it (Eq. 16,
position and orientation, as FootLanding's) follows a reference with clearance
(:func:`wbmc.stepping.swing.swing_reference`) to the footstep:

    F = k_s (x_ref(t) - x) + k_d (xd_ref(t) - xd),  M = k_r log(R_ref R^T) - k_rd w,
    tau = P J^T [F; M]                               (|F| <= max_force, M scaled alike)

``R_ref``: the sole flat with its yaw at lift-off. The footstep is replanned from the capture
point until ``replan`` of the swing, then kept. The target is ``press`` below the floor, so the
sole presses down; the swing ends when the sole is down (within ``land_height`` and
``land_tilt``, after ``land_after`` of the swing) or ``land_timeout`` after T: the sole is a
support again, FootLanding holds it where it landed. Another step may follow after
``cooldown``.

In single support Eqs. 2-3 take the stance sole for a rigid 6D contact; a sole pushes only
down, its CoP inside it. While a foot swings, :meth:`limit_total` clips the stance ankle's
torques to ``cop_margin`` of what the sole can push (:mod:`wbmc.stepping.sole_cop`; without it the
stance foot rolls onto its heel or toe within 80 ms of lift-off), the change booked on this
attractor's row.

Its C++ twin (cpp/attractors/swing_foot.hpp, the geometry in cpp/stepping.hpp) runs the whole
state machine inside the compiled tick, its memory there (:meth:`CompiledTick.memory`, so the
history rewinds it; this class reads it for :meth:`overlay` and :attr:`steps_taken`); this
class is the readable reference, tested equal to it (tests/test_compiled_swing.py). In Python
(the Python tick, or a compiled tick with another attractor in Python, as the limit on the total
comes after every attractor's torque) idle it reads the compiled tick's light state (the CoM,
its velocity, two soles by its own forward kinematics); a swing computes the Python state.
The stepping state lives in one ``runtime`` dict, so the history rewinds it.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from wbmc.attractors.base import Attractor, param, runtime
from wbmc.state import RobotState
from wbmc.stepping.sole_cop import ankle_joints, clip_to_sole
from wbmc.stepping.steps import (
    StepLimits,
    capture_point,
    choose_step,
    edge_margins,
    halfplanes,
    offset_polygon,
    omega_of,
    region_distance,
    sole_sides,
    step_gain,
)
from wbmc.stepping.support import convex_hull
from wbmc.stepping.swing import (
    feet_heading,
    flat,
    sole_rectangle,
    soles_on_floor,
    swing_reference,
    yaw_of,
)

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot, CompiledTick
    from wbmc.model import Robot

HULL_PERIOD_S = 0.01  # [s] standing on the same supports, the polygon is this old at most


def _full(state: Any) -> RobotState:  # noqa: ANN401 - a RobotState or the compiled one
    """The complete Python state (the compiled tick's light one computes it once)."""
    return state.full() if getattr(type(state), "full", None) is not None else state


def _idle_memory() -> dict[str, Any]:
    return {"phase": "idle", "steps": 0, "t_land": -math.inf}


# cpp/attractors/swing_foot.hpp's memory vector: [swing (0/1), steps, t_land, foot, stance, t0,
# yaw, x0 (3), target (3), xi_td (2), start_xy (2), footstep (2), has_xi, xi (2), hull_t,
# hull_key (the supports' site bits, low and high 32), hull count, hull (8 x 2), the feet's
# heading then (2), one spare]; feet: indices into the soles sorted by name
MEMORY_SIZE = 29 + 2 * 8
_HEADING = 42  # where the feet's heading (x-y) is kept
_NOWHERE = np.zeros(2)  # no heading: no edge gets the front margin
_SPANS = {"x0": (7, 3), "target": (10, 3), "xi_td": (13, 2), "start_xy": (15, 2),
          "footstep": (17, 2)}  # fmt: skip


_REGIONS: dict[tuple[bytes, float], np.ndarray] = {}  # drawn regions by rounded polygon


def drawn_region(
    hull: np.ndarray,
    margin: float,
    heading: np.ndarray | None = None,
    front_margin: float = 0.0,
) -> np.ndarray:
    """The feet-in-place region as drawn: :func:`offset_polygon` of ``hull`` rounded to
    0.1 mm, each edge by its margin (:func:`edge_margins`; the heading rounded to 1e-4) (a
    standing robot's polygon moves by microns: the last few are reused, ~25 us each)."""
    rounded = np.round(np.asarray(hull, dtype=float), 4)
    facing = np.round(_NOWHERE if heading is None else np.asarray(heading, dtype=float), 4)
    key = (rounded.tobytes(), float(margin), facing.tobytes(), float(front_margin))
    found = _REGIONS.get(key)
    if found is None:
        if len(_REGIONS) > 32:
            _REGIONS.clear()
        margins: float | np.ndarray = margin
        if front_margin and len(rounded) >= 3:
            margins = edge_margins(halfplanes(rounded)[0], margin, facing, front_margin)
        found = _REGIONS[key] = offset_polygon(rounded, margins)
    return found


def memory_from_compiled(
    vec: np.ndarray, soles: list[str], sites: tuple[str, ...], planes: bool = True
) -> dict:
    """The ``memory`` dict of the C++ twin's memory vector (``soles`` sorted by name, ``sites``
    the compiled model's); ``planes``: with the hull's half-planes (the Python tick's, not
    a reader's)."""
    v = np.asarray(vec, dtype=float)
    mem: dict[str, Any] = {"phase": "swing" if v[0] == 1.0 else "idle", "steps": int(v[1]),
                           "t_land": float(v[2])}  # fmt: skip
    if v[0] == 1.0:
        mem.update(swing=soles[int(v[3])], stance=soles[int(v[4])], t0=float(v[5]),
                   yaw=float(v[6]))  # fmt: skip
        for key, (i, k) in _SPANS.items():
            mem[key] = v[i : i + k].copy()
    if v[19] == 1.0:
        mem["xi"] = v[20:22].copy()
    if math.isfinite(v[22]):
        bits = int(v[23]) | (int(v[24]) << 32)
        hull = v[26 : 26 + 2 * int(v[25])].reshape(-1, 2).copy()
        if planes:
            mem["planes"] = halfplanes(hull) if len(hull) >= 3 else None
        mem.update(hull=hull, hull_t=float(v[22]),
                   hull_key=tuple(s for i, s in enumerate(sites) if bits >> i & 1),
                   heading=v[_HEADING : _HEADING + 2].copy())  # fmt: skip
    return mem


def memory_to_compiled(mem: dict, soles: list[str], robot: CompiledRobot) -> np.ndarray:
    """:func:`memory_from_compiled`'s inverse (the C++ twin's memory vector)."""
    v = np.zeros(MEMORY_SIZE)
    swing = mem.get("phase") == "swing"
    v[0:3] = (1.0 if swing else 0.0, mem.get("steps", 0), mem.get("t_land", -math.inf))
    v[3:5] = -1.0
    if swing:
        foot = soles.index(mem["swing"])
        stance = soles.index(mem["stance"]) if mem.get("stance") else 1 - foot
        v[3:7] = (foot, stance, mem.get("t0", 0.0), mem.get("yaw", 0.0))
        for key, (i, k) in _SPANS.items():
            v[i : i + k] = mem.get(key, np.zeros(k))
    if mem.get("xi") is not None:
        v[19], v[20:22] = 1.0, mem["xi"]
    v[22] = mem.get("hull_t", -math.inf)
    if math.isfinite(v[22]):
        bits = robot.mask(mem.get("hull_key", ()))
        hull = np.asarray(mem["hull"], dtype=float).reshape(-1, 2)
        v[23:26] = (bits & 0xFFFFFFFF, bits >> 32, len(hull))
        v[26 : 26 + hull.size] = hull.reshape(-1)
        v[_HEADING : _HEADING + 2] = mem.get("heading", _NOWHERE)
    return v


def feet_in_place_hold(mem: dict, xi: np.ndarray, margin: float, front_margin: float) -> bool:
    """Whether no step is due: the memory's support polygon (its half-planes, its heading) has
    ``xi`` inside the feet-in-place region (:func:`region_distance`), or there is none."""
    planes = mem["planes"]
    if planes is None:
        return True
    return region_distance(planes, xi, margin, mem.get("heading", _NOWHERE), front_margin) >= 0.0


@dataclass
class SwingFoot(Attractor):
    """Attributes (see the module docstring):
    region_margin: the feet-in-place region: the support polygon shrunk by this [m];
        front_margin: by this much more on the edges facing the way the feet point [m].
    step_margin, max_step, min_width, max_width [m], swing_s [s]: :class:`StepLimits`.
    clearance: the swing's apex above the straight line [m], at ``apex`` of the swing;
        press: the target's depth below the floor [m].
    k_spring [N/m], k_damper [N s/m], k_rot [N m/rad], k_rot_damper [N m s/rad]: the sole's
        end effector; max_force: bound on |F| [N] (the moment scaled alike).
    replan: the fraction of the swing the footstep is replanned for; land_height [m],
        land_tilt [deg], land_after (a fraction of the swing), land_timeout [s]: touchdown;
        cooldown [s] between a touchdown and the next step.
    cop_margin: the stance ankle's torques kept within this fraction of what its sole can
        push (1: to the sole's edge).
    min_gain: a step is taken only when it catches at least this much farther than the feet
        in place [m] (:func:`~wbmc.stepping.steps.step_gain`: none sideways).
    """

    kind: ClassVar[str] = "swing_foot"
    label: ClassVar[str] = "Stepping: a swing foot to the capture point"
    short: ClassVar[str] = "Step"
    requires_soles: ClassVar[bool] = True
    equation: ClassVar[str] = (
        "xi = c + cd/omega outside the region: release a sole, "
        "F = k_s (x_ref(t) - x) + k_d (xd_ref - xd);  tau = P J^T [F; M]"
    )
    summary: ClassVar[str] = (
        "Takes a step when a push carries the capture point past what the feet in place can "
        "recover: lifts a foot and sets it down beyond the capture point."
    )
    color: ClassVar[str] = "#17becf"
    order: ClassVar[float] = 7.0  # after FootLanding, before the end effectors
    reads_compiled_state: ClassVar[bool] = True  # idle: the CoM, its velocity, two soles
    compiled_reads_time: ClassVar[bool] = True  # its C++ twin reads the tick's time
    enabled: bool = param(False, label="enabled")
    region_margin: float = param(0.03, lo=0.0, hi=0.1, unit="m", step=0.005)
    front_margin: float = param(0.0, lo=0.0, hi=0.1, unit="m", step=0.005)
    step_margin: float = param(0.03, lo=0.0, hi=0.2, unit="m", step=0.005)
    max_step: float = param(0.25, lo=0.0, hi=0.5, lo_open=True, unit="m", step=0.01)
    min_width: float = param(0.12, lo=0.0, hi=0.4, unit="m", step=0.005)
    max_width: float = param(0.35, lo=0.0, hi=0.6, unit="m", step=0.01)
    swing_s: float = param(0.3, lo=0.05, hi=1.5, unit="s", step=0.01)
    clearance: float = param(0.04, lo=0.0, hi=0.2, unit="m", step=0.005)
    apex: float = param(0.3, lo=0.1, hi=0.9, step=0.05)
    press: float = param(0.005, lo=0.0, hi=0.05, unit="m", step=0.001)
    k_spring: float = param(4000.0, lo=0.0, unit="N/m", slider=(0.0, 10000.0), step=50.0)
    k_damper: float = param(120.0, lo=0.0, unit="N s/m", slider=(0.0, 400.0), step=1.0)
    k_rot: float = param(150.0, lo=0.0, unit="N m/rad", slider=(0.0, 400.0), step=1.0)
    k_rot_damper: float = param(3.0, lo=0.0, unit="N m s/rad", slider=(0.0, 10.0), step=0.1)
    max_force: float = param(300.0, lo=0.0, unit="N", slider=(0.0, 600.0), step=5.0)
    replan: float = param(0.5, lo=0.0, hi=1.0, step=0.05)
    land_height: float = param(0.01, lo=0.0, hi=0.05, unit="m", step=0.001)
    land_tilt: float = param(10.0, lo=0.0, hi=45.0, unit="deg", step=0.5)
    land_after: float = param(0.5, lo=0.0, hi=1.0, step=0.05)
    land_timeout: float = param(0.3, lo=0.0, hi=2.0, unit="s", step=0.01)
    cooldown: float = param(0.05, lo=0.0, hi=2.0, unit="s", step=0.01)
    cop_margin: float = param(0.8, lo=0.0, hi=1.0, step=0.05)
    min_gain: float = param(0.005, lo=0.0, hi=0.1, unit="m", step=0.005)
    # the stepping state (phase, swing foot, trajectory, steps taken), mutated in place
    memory: dict[str, Any] = runtime(_idle_memory)
    # computed once from the models: each sole's rectangle (4 x 2) in its site's frame [m],
    # each sole's ankle joints, a pinocchio Data for the soles' own forward kinematics
    _rects: dict[str, np.ndarray] = runtime(dict, cache=True)
    _ankles: dict[str, tuple[int, ...]] = runtime(dict, cache=True)
    _kin: dict[str, Any] = runtime(dict, cache=True)

    # --- what others read -----------------------------------------------------------------
    @property
    def steps_taken(self) -> int:
        """Steps completed since the last reset."""
        return int(self.current_memory().get("steps", 0))

    @property
    def stepping(self) -> bool:
        """Whether a foot swings now."""
        link = self._link()
        if link is not None:  # (the C++ twin's phase, without decoding its memory)
            return link[0].cpp.released_site(link[1]) >= 0
        return self.memory.get("phase") == "swing"

    # --- the compiled twin ----------------------------------------------------------------
    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/swing_foot.hpp: [region_margin, step_margin, max_step, min_width,
        max_width, swing_s, clearance, apex, press, k_spring, k_damper, k_rot, k_rot_damper,
        max_force, replan, land_height, land_tilt, land_after, land_timeout, cooldown,
        cop_margin, total mass [kg], min_gain, front_margin, then per sole sorted by name (none
        unless two): site, corners (4 x 2, the site's frame) [m], k, ankle joints (k)]."""
        model = robot.robot
        names = ("region_margin", "step_margin", "max_step", "min_width", "max_width",
                 "swing_s", "clearance", "apex", "press", "k_spring", "k_damper", "k_rot",
                 "k_rot_damper", "max_force", "replan", "land_height", "land_tilt",
                 "land_after", "land_timeout", "cooldown", "cop_margin")  # fmt: skip
        out = [float(getattr(self, n)) for n in names]
        out += [float(model.total_mass), self.min_gain, self.front_margin]
        if len(model.soles) == 2:
            for site in sorted(model.soles):
                joints = self._ankle_joints(model, site)
                rect = self._rect_of(model, site).reshape(-1)
                out += [robot.site_index(site), *rect, len(joints), *joints]
        return np.array(out, dtype=float)

    def compiles_for(self, robot: CompiledRobot) -> bool:
        """Whether the C++ twin can run on this robot: its two soles (if it has two) are sites
        with a box on their body and ankle joints (a body sole is not: Python runs it)."""
        model = robot.robot
        if len(model.soles) != 2:
            return True  # (packs no sole: idle, as the reference)
        try:
            for site in model.soles:
                robot.site_index(site)
                self._rect_of(model, site)
                self._ankle_joints(model, site)
        except (ValueError, KeyError, IndexError, RuntimeError):
            return False
        return True

    def __getstate__(self) -> dict[str, Any]:
        """A copy or a pickle is not run by this one's compiled tick: the link is left out."""
        state = dict(self.__dict__)
        state.pop("_compiled_link", None)
        return state

    def link_compiled(self, tick: CompiledTick, slot: int) -> None:
        """Called by the compiled tick that runs this attractor in its ``slot``: its memory
        is the C++ twin's from now on (read by :meth:`current_memory`)."""
        self.__dict__["_compiled_link"] = (weakref.ref(tick), slot)  # (no version bump)

    def update_memory(self, **fields: Any) -> None:
        """Set entries of the stepping state (``phase``, ``swing``, ``t0`` ...), in the C++
        twin's memory too when it runs compiled (a test's or a tool's way in)."""
        link = self._link()
        if link is None:
            self.memory.update(fields)
            return
        tick, slot = link
        soles = sorted(tick.robot.robot.soles)
        mem = tick.cpp.memory()
        current = memory_from_compiled(mem[slot], soles, tick.robot.sites)
        current.update(fields)
        mem[slot] = memory_to_compiled(current, soles, tick.robot)
        tick.cpp.set_memory(mem)
        self.memory.clear()
        self.memory.update(current)

    def _link(self) -> tuple[CompiledTick, int] | None:
        """The compiled tick running this attractor and its slot, None when it runs in Python."""
        link = self.__dict__.get("_compiled_link")
        if link is None:
            return None
        tick, slot = link[0](), link[1]
        if tick is None or slot >= len(tick.slots) or tick.slots[slot].attractor is not self:
            return None
        return tick, slot

    def current_memory(self) -> dict[str, Any]:
        """The stepping state: :attr:`memory`, or the C++ twin's when it runs compiled
        (without ``planes``, the Python tick's own)."""
        link = self._link()
        if link is None:
            return self.memory
        tick, slot = link
        vec = tick.slot_memory(slot)
        return memory_from_compiled(vec, sorted(tick.robot.robot.soles), tick.robot.sites, False)

    def overlay(self) -> dict[str, Any]:
        """What a page draws on the floor (world x-y [m], copies): ``capture_point`` (2,) or
        None before the first tick, ``region`` (k x 2) the feet-in-place region (the support
        polygon shrunk by ``region_margin`` and ``front_margin``; empty when it vanishes),
        ``footstep`` (2,) the planned sole centre while a step is chosen, else None, ``swing``
        the swing sole's site or None, ``steps`` the steps taken."""
        mem = self.current_memory()
        xi = mem.get("xi")
        hull = mem.get("hull")
        margins = (self.region_margin, mem.get("heading"), self.front_margin)
        region = np.zeros((0, 2)) if hull is None else drawn_region(hull, *margins)
        swinging = mem.get("phase") == "swing"
        footstep = mem.get("footstep") if swinging else None
        return {
            "capture_point": None if xi is None else np.array(xi[:2], dtype=float),
            "region": np.array(region, dtype=float),
            "footstep": None if footstep is None else np.array(footstep, dtype=float),
            "swing": str(mem["swing"]) if swinging else None,
            "steps": int(mem.get("steps", 0)),
        }

    def step_limits(self) -> StepLimits:
        return StepLimits(self.step_margin, self.max_step, self.min_width, self.max_width,
                          self.swing_s)  # fmt: skip

    def released_sites(self) -> tuple[str, ...]:
        link = self._link()
        if link is not None:
            site = link[0].cpp.released_site(link[1])
            return () if site < 0 else (link[0].robot.sites[site],)
        if self.memory.get("phase") == "swing":
            return (str(self.memory["swing"]),)
        return ()

    def limit_total(self, state: RobotState, tau_total: np.ndarray) -> np.ndarray:
        """While a foot swings, the stance sole's ankle torques clipped to ``cop_margin`` of
        what the sole can push with the robot's weight on it (:mod:`wbmc.stepping.sole_cop`).
        In double support Eqs. 2-3 as printed (clipped there too, the ankles go limp under a
        push: the feet stay flat but the robot falls sooner, measured). Compiled, its twin
        limits the total in C++ (cpp/attractors/swing_foot.hpp) and the controller skips this."""
        if self.memory.get("phase") != "swing":
            return tau_total
        swing = str(self.memory["swing"])
        stance = self.memory.get("stance") or next(s for s in state.robot.soles if s != swing)
        if stance not in state.contacts:
            return tau_total
        state = _full(state)
        joints = self._ankle_joints(state.robot, stance)
        rect = self._rect(state, stance)
        return clip_to_sole(state, tau_total, stance, rect, joints, self.cop_margin)

    # --- geometry -------------------------------------------------------------------------
    def _rect(self, state: RobotState, site: str) -> np.ndarray:
        """The sole's box bottom (4 corners, x-y) in the site's frame [m]."""
        return self._rect_of(state.robot, site)

    def _rect_of(self, robot: Robot, site: str) -> np.ndarray:
        found = self._rects.get(site)
        if found is None:
            found = self._rects[site] = sole_rectangle(robot.mj, site)
        return found

    def _ankle_joints(self, robot: Robot, site: str) -> tuple[int, ...]:
        joints = self._ankles.get(site)
        if joints is None:
            joints = self._ankles[site] = ankle_joints(robot, site)
        return joints

    def soles(self, state: RobotState) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each sole's (centre, 4 corners) on the floor (x-y, world) [m]."""
        model = state.robot.pin
        data = self._kin.get("data")
        if data is None:
            data = self._kin["data"] = model.createData()
        rects = {site: self._rect(state, site) for site in state.robot.soles}
        return soles_on_floor(model, data, state.q, rects)

    # --- the tick -------------------------------------------------------------------------
    def generalized_force(self, state: RobotState) -> np.ndarray:
        return np.zeros(state.nv)  # (torque() is the attractor's law)

    def torque(self, state: RobotState) -> np.ndarray:
        """The step's torques (n) [N m]: zero while the capture point is recoverable."""
        link = self._link()
        if link is None:
            return self._torque(state)
        # a tick the compiled one does not run (external forces): on the C++ twin's memory
        tick, slot = link
        soles = sorted(tick.robot.robot.soles)
        mem = tick.cpp.memory()
        self.memory.clear()
        self.memory.update(memory_from_compiled(mem[slot], soles, tick.robot.sites))
        try:
            return self._torque(state)
        finally:
            mem[slot] = memory_to_compiled(self.memory, soles, tick.robot)
            tick.cpp.set_memory(mem)

    def _torque(self, state: RobotState) -> np.ndarray:
        mem = self.memory
        if len(state.robot.soles) != 2:
            return np.zeros(state.n)
        t = float(state.time)
        mass = float(state.robot.total_mass)
        xi = capture_point(np.asarray(state.com_world), np.asarray(state.hg[:3]) / mass)
        mem["xi"] = xi
        idle = mem["phase"] == "idle"
        key = tuple(state.contacts)
        fresh = t - float(mem.get("hull_t", -math.inf)) < HULL_PERIOD_S - 1e-9
        soles = None
        if not (idle and fresh and mem.get("hull_key") == key):  # else the polygon of <10 ms
            soles = self.soles(state)
            on_floor = [c for s, (_, c) in soles.items() if s in state.contacts]
            hull = convex_hull(np.vstack(on_floor)) if on_floor else np.zeros((0, 2))
            planes = halfplanes(hull) if len(hull) >= 3 else None
            heading = feet_heading(state.robot.pin, self._kin["data"], state.robot.soles)
            mem.update(hull=hull, planes=planes, hull_t=t, hull_key=key, heading=heading)
        if idle:
            if feet_in_place_hold(mem, xi, self.region_margin, self.front_margin):
                return np.zeros(state.n)
            if t - float(mem["t_land"]) < self.cooldown:
                return np.zeros(state.n)
            soles = soles or self.soles(state)
            omega = omega_of(float(state.com_world[2]))
            gain = step_gain(xi, soles, sole_sides(soles), self.step_limits(), omega, mem["hull"])
            if gain < self.min_gain:
                return np.zeros(state.n)  # no step catches more: the feet in place do their best
            self._start_step(_full(state), xi, soles, t)
            return np.zeros(state.n)  # released from the next tick
        return self._swing(_full(state), xi, soles or self.soles(state), t)

    def _start_step(self, state: RobotState, xi: np.ndarray, soles: dict, t: float) -> None:
        choice = choose_step(xi, omega_of(float(state.com_world[2])), soles, sole_sides(soles),
                             self.step_limits())  # fmt: skip
        placement = state.ws.data.oMf[state.ws.frame_id(choice.swing)]
        yaw = yaw_of(placement.rotation)
        self.memory.update(
            phase="swing", swing=choice.swing, stance=choice.stance, t0=t,
            x0=placement.translation.copy(), yaw=yaw, xi_td=choice.xi_at_touchdown.copy(),
            start_xy=soles[choice.swing][0].copy(), footstep=choice.target_xy.copy(),
            target=self._site_target(state, choice.swing, choice.target_xy, yaw),
        )  # fmt: skip

    def _site_target(self, state: RobotState, site: str, centre_xy: np.ndarray, yaw: float):
        """Where the site goes for the sole's centre to land on ``centre_xy`` (z: -press)."""
        offset = flat(yaw)[:2, :2] @ self._rect(state, site).mean(axis=0)
        xy = np.asarray(centre_xy, dtype=float) - offset
        return np.array([xy[0], xy[1], -self.press])

    def _swing(self, state: RobotState, xi: np.ndarray, soles: dict, t: float) -> np.ndarray:
        mem = self.memory
        site = str(mem["swing"])
        elapsed = t - float(mem["t0"])
        s = elapsed / self.swing_s
        if s < self.replan:  # the footstep follows the capture point for a while
            choice = choose_step(xi, omega_of(float(state.com_world[2])), soles,
                                 sole_sides(soles), self.step_limits(),
                                 remaining_s=self.swing_s - elapsed, swing=site,
                                 start_xy=mem.get("start_xy"))  # fmt: skip
            mem["target"] = self._site_target(state, site, choice.target_xy, float(mem["yaw"]))
            mem["footstep"] = choice.target_xy.copy()
            mem["xi_td"] = choice.xi_at_touchdown.copy()
        placement = state.ws.data.oMf[state.ws.frame_id(site)]
        height = float(placement.translation[2])
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(placement.rotation[2, 2])))))
        landed = s >= self.land_after and height <= self.land_height and tilt <= self.land_tilt
        if landed or elapsed >= self.swing_s + self.land_timeout:
            mem.update(phase="idle", t_land=t, steps=int(mem["steps"]) + 1)
            return np.zeros(state.n)
        if site in state.contacts:
            return np.zeros(state.n)  # still a support this tick: the sole is held
        x_ref, xd_ref = swing_reference(mem["x0"], mem["target"], s, self.swing_s,
                                        self.clearance, self.apex)  # fmt: skip
        jac = state.frame_jacobian(site)
        vel = jac @ state.v
        force = self.k_spring * (x_ref - placement.translation) + self.k_damper * (xd_ref - vel[:3])
        r_ref = flat(float(mem["yaw"]))
        moment = self.k_rot * pin.log3(r_ref @ placement.rotation.T) - self.k_rot_damper * vel[3:]
        norm = float(np.linalg.norm(force))
        if self.max_force > 0 and norm > self.max_force:
            scale = self.max_force / norm
            force = force * scale
            moment = moment * scale
        return state.project(jac.T @ np.concatenate([force, moment]))
