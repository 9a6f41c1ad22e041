"""The real world put back, knob by knob: actuators that track torque imperfectly,
sensors that read the state imperfectly, and a controller whose model is not the plant.

The paper ends: the WBMC "was proven to be sufficiently robust to the unavoidable model errors,
while the main limitation is the strong dependence on the quality of the torque tracking,
which is highly affected by the accuracy of the sensors". Each knob of :class:`RealismSettings`
is off (0) by default; the simulation is then ideal, exactly as without this module.

- **Actuators** (:meth:`Realism.actuate`, the torque the motors apply for the command): a delay
  of whole ticks (``torque_delay_ms``), then a first-order lag of bandwidth
  ``torque_bandwidth_hz`` (exactly discretised: ``y += (1 - exp(-2 pi f dt)) (u - y)``; its step
  response after k ticks is ``1 - exp(-2 pi f k dt)``), then a constant bias per joint
  (``torque_bias_nm``, its sign per joint drawn once) and Gaussian noise per joint and tick
  (``torque_noise_nm``, the standard deviation).
- **Sensors** (:meth:`Realism.sense`, what the controller reads of MuJoCo's state): joint angles
  quantised to ``encoder_resolution_rad``, joint velocities with Gaussian noise
  (``velocity_noise_rad_s``), the base orientation turned by a random rotation vector of
  standard deviation ``imu_orientation_noise_rad`` per axis, and the base's linear [m/s] and
  angular [rad/s] velocities with Gaussian noise (``imu_velocity_noise``).
- **Model errors** (:func:`perturbed_inertias`: the controller's model differs, MuJoCo's plant
  does not): each link's mass scaled by ``1 + e``, e drawn once uniform in +-``mass_error``,
  each link's CoM moved ``com_offset_m`` in a direction drawn once, and ``payload_kg`` added to
  the plant's push body (the torso) that the controller does not know.

Everything random comes from one generator seeded with ``seed``: a run is reproducible, and
:meth:`Realism.memory` / :meth:`Realism.set_memory` let the history restore a tick exactly.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections import deque
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from wbmc.validation import Number

if TYPE_CHECKING:
    from wbmc.model import Robot

FLOOR = 1e-9  # each knob is 0 (off) or at least this, in its unit: below it the arithmetic
# (an angle divided by a 1e-320 rad quantum) overflows; no sensor or motor is that fine
REALISM_RULES: dict[str, Number] = {  # the [realism] table's keys and their allowed ranges
    "torque_bandwidth_hz": Number(0.0, 10_000.0, unit="Hz", floor=FLOOR),
    "torque_delay_ms": Number(0.0, 100.0, unit="ms", floor=FLOOR),
    "torque_noise_nm": Number(0.0, 50.0, unit="N m", floor=FLOOR),
    "torque_bias_nm": Number(0.0, 50.0, unit="N m", floor=FLOOR),
    "encoder_resolution_rad": Number(0.0, 0.1, unit="rad", floor=FLOOR),
    "velocity_noise_rad_s": Number(0.0, 10.0, unit="rad/s", floor=FLOOR),
    "imu_orientation_noise_rad": Number(0.0, 0.5, unit="rad", floor=FLOOR),
    "imu_velocity_noise": Number(0.0, 10.0, unit="m/s, rad/s", floor=FLOOR),
    "mass_error": Number(0.0, 0.9, floor=FLOOR),
    "com_offset_m": Number(0.0, 0.2, unit="m", floor=FLOOR),
    "payload_kg": Number(0.0, 50.0, unit="kg", floor=FLOOR),
    "seed": Number(0, 2**31 - 1, integer=True),
}


@dataclass(frozen=True)
class RealismSettings:
    """The ``[realism]`` table (each knob off at 0; see the module docstring for what each
    does). A bandwidth of 0 means no lag (ideal tracking), not a motor that never moves."""

    torque_bandwidth_hz: float = 0.0  # [Hz] first-order torque tracking; 0: ideal
    torque_delay_ms: float = 0.0  # [ms] rounded to whole ticks
    torque_noise_nm: float = 0.0  # [N m] standard deviation, per joint and tick
    torque_bias_nm: float = 0.0  # [N m] constant, its sign per joint drawn once
    encoder_resolution_rad: float = 0.0  # [rad] joint-angle quantum
    velocity_noise_rad_s: float = 0.0  # [rad/s] standard deviation on joint velocities
    imu_orientation_noise_rad: float = 0.0  # [rad] standard deviation per axis
    imu_velocity_noise: float = 0.0  # [m/s, rad/s] standard deviation on the base twist
    mass_error: float = 0.0  # relative, per link, uniform in +-mass_error, drawn once
    com_offset_m: float = 0.0  # [m] per link, a direction drawn once
    payload_kg: float = 0.0  # [kg] on the push body, unknown to the controller
    seed: int = 0

    @classmethod
    def parse(cls, table: dict[str, Any], where: str = "realism") -> RealismSettings:
        """The table checked key by key (raises :class:`~wbmc.validation.ValidationError`
        naming ``realism.<key>``, what was given and what is allowed)."""
        from wbmc.validation import ValidationError, choices

        values: dict[str, Any] = {}
        for key, value in table.items():
            rule = REALISM_RULES.get(key)
            if rule is None:
                raise ValidationError((where, key), "unknown key", choices(REALISM_RULES))
            values[key] = rule.check(value, (where, key))
        if "seed" in values:
            values["seed"] = int(values["seed"])
        return cls(**values)

    def as_table(self) -> dict[str, Any]:
        """The settings as the scene table (every key; metrics.json echoes it)."""
        return asdict(self)

    @property
    def active(self) -> tuple[str, ...]:
        """The knobs that are on (non-zero), the seed aside."""
        return tuple(f.name for f in fields(self) if f.name != "seed" and getattr(self, f.name))

    @property
    def model_knobs(self) -> tuple[float, float, float, int]:
        """What the plant's and the controller's models are built with (changed at a reset)."""
        return (self.mass_error, self.com_offset_m, self.payload_kg, self.seed)

    @property
    def model_error(self) -> bool:
        return bool(self.mass_error or self.com_offset_m)


class Realism:
    """The actuator and sensor models of one simulation (its state: the delay line, the lag's
    output, the generator). The loop thread only.

    Args:
        settings: the knobs.
        n: actuated joints; dt: the control period [s]; floating: whether the state has a
            free base (qpos[:7], qvel[:6] in MuJoCo's order); joint_qpos, joint_dof: the
            joints' indices in MuJoCo's qpos and qvel (their angles are quantised).
    """

    def __init__(
        self,
        settings: RealismSettings,
        n: int,
        dt: float,
        floating: bool,
        joint_qpos: np.ndarray,
        joint_dof: np.ndarray,
    ) -> None:
        self.n = int(n)
        self.dt = float(dt)
        self.floating = bool(floating)
        self.joint_qpos = np.asarray(joint_qpos, dtype=int)
        self.joint_dof = np.asarray(joint_dof, dtype=int)
        self.settings = settings
        self.reset()

    # --- settings -----------------------------------------------------------------------
    def update(self, settings: RealismSettings) -> None:
        """New knobs (live, from the page); the state is kept where it still means something
        (a new seed or bias redraws)."""
        old, self.settings = self.settings, settings
        self._memory = None
        if settings.seed != old.seed:
            self.reset()
            return
        self._delay_ticks = self.delay_ticks
        while len(self._line) > self._delay_ticks:
            self._line.popleft()

    @property
    def delay_ticks(self) -> int:
        return int(round(self.settings.torque_delay_ms * 1e-3 / self.dt))

    @property
    def lag_alpha(self) -> float:
        """The lag's gain per tick: ``1 - exp(-2 pi f dt)`` (1: no lag)."""
        f = self.settings.torque_bandwidth_hz
        return 1.0 if f <= 0 else 1.0 - math.exp(-2.0 * math.pi * f * self.dt)

    @property
    def settings(self) -> RealismSettings:
        """The knobs (assigning them also tells the tick which models are on)."""
        return self._settings

    @settings.setter
    def settings(self, settings: RealismSettings) -> None:
        s = self._settings = settings
        # read every tick (Simulation.step): worked out once per change of the knobs
        self.acts = bool(s.torque_bandwidth_hz or s.torque_delay_ms or s.torque_noise_nm
                         or s.torque_bias_nm)  # fmt: skip
        self.senses = bool(s.encoder_resolution_rad or s.velocity_noise_rad_s
                           or s.imu_orientation_noise_rad or s.imu_velocity_noise)  # fmt: skip

    def reset(self) -> None:
        """The state of a fresh start: no command seen yet, the generator at its seed, the
        bias signs drawn."""
        self.rng = np.random.default_rng(self.settings.seed)
        self.bias_sign = np.where(self.rng.random(self.n) < 0.5, -1.0, 1.0)
        self._delay_ticks = self.delay_ticks
        self._line: deque[np.ndarray] = deque()
        self._applied: np.ndarray | None = None
        self._memory: tuple | None = None  # the last memory() while the models are off

    # --- the models ---------------------------------------------------------------------
    def actuate(self, tau_cmd: np.ndarray) -> np.ndarray:
        """The torque [N m] the motors apply this tick for the command ``tau_cmd`` (n)."""
        s = self.settings
        u = np.asarray(tau_cmd, dtype=float)
        if self._delay_ticks:
            self._line.append(u.copy())
            if len(self._line) > self._delay_ticks:
                u = self._line.popleft()
            else:  # the first ticks: the first command (the motors held it)
                u = self._line[0]
        if self._applied is None:
            self._applied = u.copy()  # the lag starts settled on the first command
        else:
            self._applied += self.lag_alpha * (u - self._applied)
        out = self._applied.copy()
        if s.torque_bias_nm:
            out += s.torque_bias_nm * self.bias_sign
        if s.torque_noise_nm:
            out += self.rng.normal(0.0, s.torque_noise_nm, self.n)
        return out

    def sense(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the controller reads (copies of MuJoCo's ``qpos``, ``qvel`` with the sensor
        errors); the plant's state is not touched."""
        s = self.settings
        q, v = np.array(qpos, dtype=float), np.array(qvel, dtype=float)
        if s.encoder_resolution_rad:
            res = s.encoder_resolution_rad
            q[self.joint_qpos] = np.round(q[self.joint_qpos] / res) * res
        if s.velocity_noise_rad_s:
            v[self.joint_dof] += self.rng.normal(0.0, s.velocity_noise_rad_s, len(self.joint_dof))
        if self.floating and s.imu_orientation_noise_rad:
            q[3:7] = _turned(q[3:7], self.rng.normal(0.0, s.imu_orientation_noise_rad, 3))
        if self.floating and s.imu_velocity_noise:
            v[:6] += self.rng.normal(0.0, s.imu_velocity_noise, 6)
        return q, v

    # --- the history ----------------------------------------------------------------------
    def memory(self) -> tuple:
        """Everything the next ticks depend on (copies): restore with :meth:`set_memory`.
        While the models are off nothing changes: the same tuple is given again."""
        if self._memory is not None and not (self.acts or self.senses):
            return self._memory
        applied = None if self._applied is None else self._applied.copy()
        self._memory = (self.settings, self.rng.bit_generator.state, self.bias_sign.copy(),
                        tuple(x.copy() for x in self._line), applied)  # fmt: skip
        return self._memory

    def set_memory(self, memory: tuple) -> None:
        settings, rng_state, bias_sign, line, applied = memory
        self.settings = settings
        self._memory = None
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = rng_state
        self.bias_sign = bias_sign.copy()
        self._delay_ticks = self.delay_ticks
        self._line = deque(x.copy() for x in line)
        self._applied = None if applied is None else applied.copy()


def _turned(quat_wxyz: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    """``quat_wxyz`` turned by the rotation vector ``rotvec`` [rad] (world frame, unit)."""
    angle = float(np.linalg.norm(rotvec))
    if angle == 0.0:
        return quat_wxyz
    axis = rotvec / angle
    dq = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
    w1, x1, y1, z1 = dq
    w2, x2, y2, z2 = quat_wxyz
    out = np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])  # fmt: skip
    return out / np.linalg.norm(out)


def perturbed_inertias(
    masses: np.ndarray, settings: RealismSettings
) -> tuple[np.ndarray, np.ndarray]:
    """The model error of the controller: per link (``masses``, the nominal [kg]) the mass
    factor ``1 + e`` (e uniform in +-mass_error) and the CoM offset [m] (``com_offset_m`` in a
    uniformly drawn direction), drawn once from ``seed`` (a generator of their own: the same
    model error whatever the other knobs)."""
    rng = np.random.default_rng([settings.seed, 1])
    k = len(masses)
    factor = 1.0 + settings.mass_error * rng.uniform(-1.0, 1.0, k)
    direction = rng.normal(size=(k, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return factor, settings.com_offset_m * direction


def controller_robot(robot: Robot, settings: RealismSettings) -> Robot:
    """The robot as the controller knows it: ``robot`` itself, or with the model error a copy
    whose pinocchio inertias are perturbed (:func:`perturbed_inertias`: each link's mass and
    rotational inertia scaled by its factor, its CoM moved by its offset). MuJoCo's model, the
    plant, is the same object: only the controller's dynamics differ. (The loaded model was
    checked against MuJoCo first; this error is the one the user asked for.)"""
    if not settings.model_error:
        return robot
    import pinocchio as pin

    model = pin.Model(robot.pin)
    links = range(1, model.njoints)
    masses = np.array([model.inertias[i].mass for i in links])
    factor, offset = perturbed_inertias(masses, settings)
    for k, i in enumerate(links):
        nominal = model.inertias[i]
        model.inertias[i] = pin.Inertia(
            nominal.mass * factor[k], nominal.lever + offset[k], nominal.inertia * factor[k]
        )
    return dataclasses.replace(robot, pin=model)


def plant_model(robot: Robot, settings: RealismSettings) -> mujoco.MjModel:
    """MuJoCo's model of the plant: ``robot.mj`` itself, or with a payload a copy whose push
    body carries ``payload_kg`` more at its CoM (the controller's model does not)."""
    if not settings.payload_kg:
        return robot.mj
    mj = copy.deepcopy(robot.mj)
    body = mj.body(robot.push_body or mj.body(1).name).id
    mj.body_mass[body] += settings.payload_kg  # a point mass at the body's CoM
    data = mujoco.MjData(mj)
    mujoco.mj_setConst(mj, data)
    return mj
