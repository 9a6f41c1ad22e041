"""A scene's starting posture: ``keyframe``, ``initial_q`` and ``base_height``.

- ``keyframe = "name"``: one of the model's keyframes (optional).
- ``initial_q = { joint = value }``: joints of the model ([rad]; [m] for a slide joint), each
  within the joint's range from MuJoCo's compiled model (a model written in degrees is
  compiled to radians). With a keyframe it is applied on top of it (the keyframe's other
  joints kept); without one, on top of the model's ``qpos0``.
- ``base_height = z``: [m] a floating base's root body height, a finite number in (0, 10];
  refused for a fixed base.

Without any of them the simulation starts at the model's ``qpos0`` (MuJoCo's default pose:
every joint at 0 within its range, a free root where the file places it). Every value is
checked by a rule of :mod:`wbmc.validation`; an error names ``initial_q.<joint>`` (or
``base_height``) and the allowed range. This module imports neither viser nor rerun.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from wbmc.scene.schema import Ctx, choices, name_of, show
from wbmc.validation import Number

BASE_HEIGHT = Number(0.0, 10.0, lo_open=True, unit="m")  # a floating base's start height


def joint_rule(ctx: Ctx, joint: str) -> Number:
    """The rule of ``initial_q.<joint>``: a finite number within the joint's range."""
    info = ctx.info
    unit = "m" if joint in info.slide_joints else "rad"
    i = info.joints.index(joint)
    limits = info.joint_ranges[i] if i < len(info.joint_ranges) else None
    if limits is None:
        return Number(unit=unit)
    lo, hi = limits
    return Number(lo if math.isfinite(lo) else None, hi if math.isfinite(hi) else None, unit=unit)


def initial_q(ctx: Ctx, value: Any) -> dict[str, float]:
    """The ``initial_q`` table: ``{joint: value}``, each a joint of the model (no other key)
    within its range."""
    joints = ctx.info.joints
    if not isinstance(value, Mapping):
        raise ctx.fail(
            ("initial_q",),
            f"must be a table of joint angles, got {show(value)}",
            "{ <joint> = <angle [rad]> }, the joints: " + choices(joints),
        )
    out: dict[str, float] = {}
    for key, x in value.items():
        name = name_of(ctx, ("initial_q", key), key, joints, "joint")
        out[name] = float(ctx.check(joint_rule(ctx, name), ("initial_q", name), x))
    return out


def base_height(ctx: Ctx, value: Any) -> float:
    """The ``base_height`` field [m]: a floating base's root height, in (0, 10]."""
    if not ctx.info.floating:
        raise ctx.fail(
            ("base_height",),
            "the model has a fixed base (no free root joint): it has no base height to set",
            "no base_height for a fixed-base model",
        )
    return float(ctx.check(BASE_HEIGHT, ("base_height",), value))


def keyframe(ctx: Ctx, value: Any) -> str:
    """The ``keyframe`` field: one of the model's keyframes."""
    keys = ctx.info.keyframes
    if not keys:
        raise ctx.fail(
            ("keyframe",),
            f"the model has no keyframes, got {show(value)}",
            "no keyframe (the model's qpos0), or initial_q / base_height",
        )
    return name_of(ctx, ("keyframe",), value, keys, "keyframe")


def parse_posture(
    ctx: Ctx, top: Mapping[str, Any]
) -> tuple[str | None, dict[str, float], float | None]:
    """``(keyframe, initial_q, base_height)`` of a scene's top table (None, {} and None when
    not given)."""
    key = keyframe(ctx, top["keyframe"]) if "keyframe" in top else None
    q = initial_q(ctx, top["initial_q"]) if "initial_q" in top else {}
    z = base_height(ctx, top["base_height"]) if "base_height" in top else None
    return key, q, z
