"""Which feet touch the floor, read from the MuJoCo simulation every tick."""

from __future__ import annotations

import mujoco
import numpy as np

from wbmc.check import ContactPoint
from wbmc.compiled import sole_sensors
from wbmc.model import KEY_PREFIX, custom_text, foot_geom_name, model_data
from wbmc.stepping.support import geom_bottom_points

MIN_SUPPORT_FORCE_N = 1.0  # a sole pressing less than this on the floor is not a support
BODY_SOLE_FLAT_M = 0.001  # [m] a body sole is flat when its every geom is this close to the floor


def foot_geom(mj: mujoco.MjModel, site: str) -> str:
    """The geom of a foot that touches the floor: ``wbmc:foot_geom:<site>``, else the geom
    named like the site (a point foot's sphere)."""
    name = foot_geom_name(mj, site)
    if mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, name) < 0:
        raise ValueError(
            f"foot {site!r}: no geom {name!r}; name the foot's geom in the model with "
            f'<custom><text name="{KEY_PREFIX}foot_geom:{site}" data="GEOM"/></custom>'
        )
    return name


def touch_sensor(mj: mujoco.MjModel, site: str) -> str:
    """The touch sensor of a foot: ``wbmc:touch_sensor:<site>``, else the sensor
    ``<site>_touch``, else the one touch sensor on a site of the foot's body."""
    sensors = [mj.sensor(i).name for i in range(mj.nsensor)]
    named = custom_text(mj, f"{KEY_PREFIX}touch_sensor:{site}")
    if named is None and f"{site}_touch" in sensors:
        named = f"{site}_touch"
    if named is None:
        body = int(mj.site_bodyid[mj.site(site).id])
        on_body = [
            sensors[i]
            for i in range(mj.nsensor)
            if int(mj.sensor_type[i]) == int(mujoco.mjtSensor.mjSENS_TOUCH)
            and int(mj.site_bodyid[mj.sensor_objid[i]]) == body
        ]
        named = on_body[0] if len(on_body) == 1 else None
    if named is None or named not in sensors:
        raise ValueError(
            f"foot {site!r}: no touch sensor {named or f'{site}_touch'!r} (nor exactly one on "
            f'its body); name it with <custom><text name="{KEY_PREFIX}touch_sensor:{site}" '
            'data="SENSOR"/></custom>'
        )
    return named


class SoleContacts:
    """Which soles support the robot, for the controller.

    A sole is a support when its touch sensor (normal force in a thin volume at the sole)
    reads more than ``min_force`` [N], or when it pressed on the floor less than
    ``persist_s`` ago and has not risen more than ``persist_height`` [m] since: a foot that a
    push briefly unloads (tipping the robot onto the other foot's edge) stays a support, so
    the controller keeps pushing it back onto the floor instead of switching to a
    single-support model that would let the leg float. ``persist_s = 0`` gives the raw
    sensor reading.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        floor: str = "floor",
        min_force: float = MIN_SUPPORT_FORCE_N,
        persist_s: float = 0.5,
        persist_height: float = 0.05,
        flat_height: float = 0.005,
        sites: tuple[str, ...] | None = None,
        points: dict[str, ContactPoint] | None = None,
    ) -> None:
        """``sites``: the feet (None: the model's ``wbmc:feet``). Each foot's geom and touch
        sensor are the model's (:func:`foot_geom`, :func:`touch_sensor`);
        a foot is "flat" on the floor when its site is within ``flat_height`` [m] of it (a
        point foot's site is its centre: pass about its radius). ``points``: the feet as
        :class:`~wbmc.check.ContactPoint` (sites, geoms or bodies); a foot without a touch
        sensor then presses by MuJoCo's contact list (its geoms on anything not the robot's)."""
        self.sites = model_data(model).feet if sites is None else tuple(sites)
        if points is not None and not all(_has_sensor(model, s, points) for s in self.sites):
            self._init_from_contacts(model, points, float(flat_height), min_force)
            return
        self.flat_height = float(flat_height)
        self.persist_s = float(persist_s)
        self.persist_height = float(persist_height)
        self.sole_site = [model.site(s).id for s in self.sites]
        k = len(self.sites)
        self.floor = model.geom(floor).id
        self.foot_geoms = {model.geom(foot_geom(model, s)).id: s for s in self.sites}
        self.min_force = float(min_force)
        self.sensor_adr = [
            int(model.sensor_adr[model.sensor(touch_sensor(model, s)).id]) for s in self.sites
        ]
        # update() in C++ (None: not installed); then the memory below lives there
        self._fast = sole_sensors(
            self.sensor_adr,
            self.sole_site,
            self.min_force,
            self.flat_height,
            self.persist_s,
            self.persist_height,
        )
        self._last_touch = [-np.inf] * k  # sim time each foot last pressed [s]
        self._touch_z = [0.0] * k  # its height then [m]
        self._views: tuple = ()  # (data, sensordata, site_xpos): views made once per MjData
        self._sets: dict[tuple[bool, ...], tuple[str, ...]] = {}
        self._bit_sets: dict[int, tuple[tuple[str, ...], tuple[str, ...]]] = {}

    # The estimator's memory, per foot: read and set whole (a list of floats), wherever it lives.
    @property
    def _last_touch(self) -> list[float]:
        """Sim time each foot last pressed [s] (-inf: not since the start)."""
        fast = self._fast
        return fast.last_touch if fast is not None else self._py_last_touch

    @_last_touch.setter
    def _last_touch(self, value: list[float]) -> None:
        if self._fast is not None:
            self._fast.last_touch = [float(x) for x in value]
        else:
            self._py_last_touch = list(value)

    @property
    def _touch_z(self) -> list[float]:
        """Each foot's height when it last pressed [m]."""
        fast = self._fast
        return fast.touch_z if fast is not None else self._py_touch_z

    @_touch_z.setter
    def _touch_z(self, value: list[float]) -> None:
        if self._fast is not None:
            self._fast.touch_z = [float(x) for x in value]
        else:
            self._py_touch_z = list(value)

    def _init_from_contacts(
        self, model: mujoco.MjModel, points: dict[str, ContactPoint], flat: float, min_force: float
    ) -> None:
        """Feet pressing by the contact list: per foot its geoms, its point, its flat height."""
        self._fast = None  # (the contact list is read in Python)
        self.points = [points[s] for s in self.sites]
        self.foot_geoms = {g: p.name for p in self.points for g in p.geoms}
        self.flat_heights = [  # above the surface
            0.005 if p.point else BODY_SOLE_FLAT_M if p.kind == "body" else flat
            for p in self.points
        ]
        root = int(model.body_rootid[self.points[0].body]) if self.points else 0
        self.robot_geoms = {
            g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] == root
        }
        self.floor = -1
        self.min_force = float(min_force)
        self.sensor_adr = []
        self._views = ()
        self._sets = {}
        self._wrench = np.zeros(6)
        self._model = model
        k = len(self.sites)
        self._last_touch, self._touch_z = [-np.inf] * k, [0.0] * k
        self.persist_s, self.persist_height = 0.5, 0.05

    def _contact_list(self, data: mujoco.MjData) -> tuple[list[float], list[float]]:
        """(normal force [N], height [m]) of each foot from MuJoCo's contact list."""
        force = [0.0] * len(self.sites)
        index = {s: i for i, s in enumerate(self.sites)}
        n = data.ncon
        if n:
            con = data.contact
            for i, (g1, g2) in enumerate(
                zip(con.geom1[:n].tolist(), con.geom2[:n].tolist(), strict=True)
            ):
                for mine, other in ((g1, g2), (g2, g1)):
                    if mine in self.foot_geoms and other not in self.robot_geoms:
                        mujoco.mj_contactForce(self._model, data, i, self._wrench)
                        force[index[self.foot_geoms[mine]]] += abs(float(self._wrench[0]))
        z = [self._height(data, p) for p in self.points]
        return force, z

    def _height(self, data: mujoco.MjData, p: ContactPoint) -> float:
        """A foot's height [m]: a body's (a sole of several geoms) the highest of its geoms'
        lowest points (flat: every geom on the floor; a sole rolled onto an edge is not); a
        site or geom: its point, less a point foot's radius."""
        if p.kind == "body" and p.geoms:
            return max(float(geom_bottom_points(self._model, data, g)[:, 2].min()) for g in p.geoms)
        return float((data.xpos[p.body] + data.xmat[p.body].reshape(3, 3) @ p.pos)[2]) - p.radius

    def _set(self, on: tuple[bool, ...]) -> tuple[str, ...]:
        found = self._sets.get(on)
        if found is None:
            found = self._sets[on] = tuple(s for s, x in zip(self.sites, on, strict=True) if x)
        return found

    def touching(self, data: mujoco.MjData) -> tuple[str, ...]:
        """Soles pressing on the floor now and flat on it (centre within ``flat_height`` of
        the floor: a foot rolled onto an edge presses, but is not standing flat)."""
        if self.sensor_adr == [] and self.sites:  # no touch sensors: the contact list
            force, z = self._contact_list(data)
            return self._set(tuple(self._flat_at(i, force[i], z[i]) for i in range(len(z))))
        sensordata, site_xpos = data.sensordata, data.site_xpos
        flat = tuple(
            self._flat_press(
                float(sensordata[self.sensor_adr[i]]), float(site_xpos[self.sole_site[i], 2])
            )
            for i in range(len(self.sites))
        )
        return self._set(flat)

    def _flat_press(self, force: float, z: float) -> bool:
        """A sole presses on the floor (> ``min_force``) and lies flat on it."""
        return force > self.min_force and z < self.flat_height

    def _flat_at(self, i: int, force: float, z: float) -> bool:
        return force > self.min_force and z < self.flat_heights[i]

    def __call__(self, data: mujoco.MjData) -> tuple[str, ...]:
        return self.update(data)[0]

    def update(self, data: mujoco.MjData) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Advance the estimator one tick: (supports, soles touching now), one sensor read."""
        fast = self.compiled_sensors(data)
        if fast is not None:  # the same decisions in C++, on the data's arrays bound once
            return self.sets_of(fast.update(data.time))
        listed = self.sensor_adr == [] and bool(self.sites)  # no touch sensors: contact list
        if listed:
            forces, heights = self._contact_list(data)
        else:
            views = self._views
            if not views or views[0] is not data:  # each attribute read builds a view (~0.2 us)
                views = self._views = (data, data.sensordata, data.site_xpos)
            _, sensordata, site_xpos = views
        t = data.time
        k = len(self.sites)
        support = [False] * k
        touch = [False] * k
        for i in range(k):
            if listed:
                force, z = forces[i], heights[i]
            else:
                force = float(sensordata[self.sensor_adr[i]])
                z = float(site_xpos[self.sole_site[i], 2])
            if t < self._last_touch[i]:  # time went back: a reset
                self._last_touch[i] = -np.inf
            touch[i] = self._flat_at(i, force, z) if listed else self._flat_press(force, z)
            if force > self.min_force:
                self._last_touch[i] = t
                self._touch_z[i] = z
                support[i] = True
            else:
                support[i] = (
                    t - self._last_touch[i] < self.persist_s
                    and z - self._touch_z[i] < self.persist_height
                )
        return self._set(tuple(support)), self._set(tuple(touch))

    def compiled_sensors(self, data: mujoco.MjData) -> object | None:
        """The C++ update (``_wbmc_tick.SoleSensors``) bound to ``data``'s arrays, or None
        when the feet are read in Python."""
        fast = self._fast
        if fast is not None:
            views = self._views
            if not views or views[0] is not data:
                views = self._views = (data, data.sensordata, data.site_xpos)
                try:
                    fast.bind(views[1], views[2])
                except (TypeError, ValueError):  # not an MjData's own arrays: Python reads them
                    self._py_last_touch, self._py_touch_z = fast.last_touch, fast.touch_z
                    self._fast = None
        return self._fast

    def sets_of(self, bits: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(supports, soles touching now) of the C++ update's bits (supports in bits 0..k-1,
        touching in bits 32..32+k-1)."""
        found = self._bit_sets.get(bits)
        if found is None:
            k = range(len(self.sites))
            found = self._bit_sets[bits] = (
                self._set(tuple(bool((bits >> i) & 1) for i in k)),
                self._set(tuple(bool((bits >> (32 + i)) & 1) for i in k)),
            )
        return found

    def forces(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(points (m, 3) [m], world forces on the feet (m, 3) [N]) of the foot-floor contacts."""
        points, forces, _ = self.foot_forces(model, data)
        return points, forces

    def foot_forces(
        self, model: mujoco.MjModel, data: mujoco.MjData
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`forces` and, per contact, the index of its foot in :attr:`sites` (m,)."""
        n = data.ncon
        if n == 0:
            return _NO_POINTS, _NO_POINTS, _NO_FEET
        con = data.contact  # the arrays once (each access builds a wrapper)
        floor, feet = self.floor, self.foot_geoms
        keep, sign, sole = [], [], []  # a Python loop: a handful of contacts, numpy costs more
        pairs = zip(con.geom1[:n].tolist(), con.geom2[:n].tolist(), strict=True)
        for i, (g1, g2) in enumerate(pairs):
            if floor < 0:  # the contact list's feet: on anything that is not the robot
                mine = g1 if g1 in feet and g2 not in self.robot_geoms else g2
                if mine not in feet or (g1 if mine == g2 else g2) in self.robot_geoms:
                    continue
                keep.append(i)
                sign.append(-1.0 if mine == g1 else 1.0)
                sole.append(self.sites.index(feet[mine]))
            elif (g1 == floor and g2 in feet) or (g2 == floor and g1 in feet):
                keep.append(i)
                sign.append(1.0 if g1 == floor else -1.0)  # the normal points from geom1 to 2
                sole.append(self.sites.index(feet[g2 if g1 == floor else g1]))
        if not keep:
            return _NO_POINTS, _NO_POINTS, _NO_FEET
        wrench = np.empty((len(keep), 6))  # in the contact frame, on geom2
        for k, i in enumerate(keep):
            mujoco.mj_contactForce(model, data, i, wrench[k])
        frames = con.frame[keep].reshape(-1, 3, 3)  # rows: the frame's axes in world
        f_on_foot = np.einsum("kji,kj,k->ki", frames, wrench[:, :3], np.array(sign))
        return con.pos[keep], f_on_foot, np.array(sole, dtype=int)


def _has_sensor(model: mujoco.MjModel, site: str, points: dict[str, ContactPoint]) -> bool:
    """Whether a foot is a site with a foot geom and a touch sensor (then read as before)."""
    if points[site].kind != "site":
        return False
    try:
        touch_sensor(model, site)
        foot_geom(model, site)
    except ValueError:
        return False
    return True


_NO_POINTS = np.zeros((0, 3))
_NO_POINTS.setflags(write=False)
_NO_FEET = np.zeros(0, dtype=int)
_NO_FEET.setflags(write=False)


class FixedBaseContacts:
    """A fixed-base robot's contacts: its base, always (the permanent 6D contact of
    :func:`wbmc.model.load_robot`); the same interface as :class:`SoleContacts`."""

    def __init__(self, sites: tuple[str, ...]) -> None:
        self.sites = tuple(sites)
        self.foot_geoms: dict[int, str] = {}  # no feet: the base is held

    def touching(self, data: mujoco.MjData) -> tuple[str, ...]:
        return self.sites

    def __call__(self, data: mujoco.MjData) -> tuple[str, ...]:
        return self.sites

    def update(self, data: mujoco.MjData) -> tuple[tuple[str, ...], tuple[str, ...]]:
        return self.sites, self.sites

    def forces(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return _NO_POINTS, _NO_POINTS

    def foot_forces(
        self, model: mujoco.MjModel, data: mujoco.MjData
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _NO_POINTS, _NO_POINTS, _NO_FEET


POINT_FOOT_FLAT_M = 0.03  # [m] a point foot's centre this close to the floor: it stands on it


def contact_estimator(robot: object, model: mujoco.MjModel) -> SoleContacts | FixedBaseContacts:
    """The contact estimator of a robot: its feet's (soles, or point feet), or its fixed
    base."""
    if not getattr(robot, "floating", True):
        return FixedBaseContacts(robot.contact_sites)  # type: ignore[attr-defined]
    sites = tuple(robot.contact_sites)  # type: ignore[attr-defined]
    points = getattr(robot, "contact_points", None) or None
    if getattr(robot, "point_contacts", ()):
        return SoleContacts(model, sites=sites, flat_height=POINT_FOOT_FLAT_M, points=points)
    return SoleContacts(model, sites=sites, points=points)
