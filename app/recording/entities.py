"""What the recording holds and how the viewer lays it out: entity paths, series, the blueprint.

Pure names and layout (no Rerun stream): the per-tick logger (:mod:`wbmc.app.recording.tick_logger`)
fills these entities, the reader (:mod:`wbmc.app.recording.reader`) reads them back, and
:func:`blueprint` arranges them in the viewer. The studied ("focus") joint is data passed in:
``None`` means the first joint.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import rerun.blueprint as rrb

SIM_TIMELINE = "sim_time"
"""The duration timeline every temporal row is logged on [s]."""

TORQUE_EXTRA_GROUPS: tuple[str, ...] = ("gc", "total", "cmd")
"""The ``/tau/<group>`` groups logged besides the attractors."""

MEASURE_NAMES: tuple[str, ...] = (
    "effort",
    "momentum_joint",
    "momentum_linear",
    "momentum_angular",
)
MEASURE_LABELS: dict[str, str] = {
    "effort": "effort E [N^2 m^2]",
    "momentum_joint": "|M v| joint momentum",
    "momentum_linear": "|h_lin| [kg m/s]",
    "momentum_angular": "|h_ang| [kg m^2/s]",
}

Q_PATH = "/q"
FOCUS_PATH = "/focus"
COM_PATH = "/world/com"
PUSHES_PATH = "/world/pushes"
SATURATION_PATH = "/saturation/count"

_EXTRA_COLORS = {"gc": "#000000", "total": "#444444", "cmd": "#999999"}


def tau_path(group: str) -> str:
    """Entity path of a torque group (an attractor, ``gc``, ``total``, ``cmd``): one instance
    per joint."""
    return f"/tau/{group}"


def measure_path(name: str) -> str:
    """Entity path of one of :data:`MEASURE_NAMES`."""
    return f"/measures/{name}"


def group_color(group: str) -> list[int]:
    """The RGB colour of a torque group: the attractor's own colour (as in the GUI and the
    figure, from its class), GC black, total and cmd greys."""
    from wbmc.attractors import color_of

    hex_color = _EXTRA_COLORS.get(group) or color_of(group)
    return [int(hex_color[i : i + 2], 16) for i in (1, 3, 5)]


def check_names(kind: str, names: Sequence[str]) -> tuple[str, ...]:
    """``names`` as a tuple, checked to be unique entity path parts (``[A-Za-z0-9_-]+``)."""
    names = tuple(names)
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate {kind} names: {names}")
    for name in names:
        if not name or not all(c.isalnum() or c in "_-" for c in name):
            raise ValueError(f"{kind} name {name!r} must be [A-Za-z0-9_-]+ (an entity path part)")
    return names


def check_attractor_names(attractor_names: Sequence[str]) -> tuple[str, ...]:
    """:func:`check_names` for attractors, which must also not be one of
    :data:`TORQUE_EXTRA_GROUPS`."""
    names = check_names("attractor", attractor_names)
    clash = set(names) & set(TORQUE_EXTRA_GROUPS)
    if clash:
        raise ValueError(f"attractor names clash with the torque groups: {sorted(clash)}")
    return names


def default_focus(joint_names: Sequence[str], focus_joint: str | None) -> str | None:
    """The studied joint: ``focus_joint``, or the first joint when it is ``None`` (``None``
    when there are no joints)."""
    if focus_joint is not None:
        return focus_joint
    return joint_names[0] if len(joint_names) else None


def channels(
    joint_names: Sequence[str], attractor_names: Sequence[str], focus_joint: str | None = None
) -> list[tuple[str, int]]:
    """Every scalar entity and its instance count, in the order of the recorder's buffer
    columns (``/focus`` only with a ``focus_joint``)."""
    groups = (*attractor_names, *TORQUE_EXTRA_GROUPS)
    n = len(joint_names)
    out = [(tau_path(g), n) for g in groups]
    out.append((Q_PATH, n))
    if focus_joint is not None:
        out.append((FOCUS_PATH, len(groups)))
    out += [(measure_path(m), 1) for m in MEASURE_NAMES]
    out.append((SATURATION_PATH, 1))
    return out


def channel_paths(
    joint_names: Sequence[str], attractor_names: Sequence[str], focus_joint: str | None = None
) -> list[str]:
    """Every scalar entity path, in the order of the recorder's buffer columns."""
    return [path for path, _ in channels(joint_names, attractor_names, focus_joint)]


def blueprint(
    joint_names: Sequence[str],
    attractor_names: Sequence[str],
    focus_joint: str | None = None,
) -> rrb.Blueprint:
    """The viewer layout for studying the controller.

    Left: a tab per torque group (one TimeSeriesView per attractor, then gc, total and cmd, each
    with every joint as a series, so joints toggle in the legend), above the "paper figure" of
    ``focus_joint`` (every group's torque on that joint, ``/focus``; ``None``: the first joint).
    Right: the 3D ``/world`` view (CoM, pushes) above tabs for the joint positions and the
    measures (a grid of one plot per measure plus the saturation count).
    """
    import rerun.blueprint as rrb

    joint_names = check_names("joint", joint_names)
    attractor_names = check_names("attractor", attractor_names)
    focus_joint = default_focus(joint_names, focus_joint)
    if focus_joint not in joint_names:
        raise ValueError(f"focus joint {focus_joint!r} is not one of {joint_names}")
    groups = (*attractor_names, *TORQUE_EXTRA_GROUPS)

    torque_tabs = rrb.Tabs(
        *[rrb.TimeSeriesView(origin=f"/tau/{g}", name=f"tau {g} [N m]") for g in groups],
        name="torques per group",
    )
    focus = rrb.TimeSeriesView(origin=FOCUS_PATH, name=f"{focus_joint}: torque contributions [N m]")
    measures = rrb.Grid(
        *[
            rrb.TimeSeriesView(origin=measure_path(m), name=MEASURE_LABELS[m])
            for m in MEASURE_NAMES
        ],
        rrb.TimeSeriesView(origin=SATURATION_PATH, name="saturated joints"),
        name="measures",
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(torque_tabs, focus, name="torques"),
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="world"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="/q", name="q [rad]"),
                    measures,
                    active_tab=1,
                ),
                row_shares=[1.0, 1.2],
            ),
            column_shares=[1.4, 1.0],
        ),
        collapse_panels=False,
    )
