"""The measured scores of a controller setting, each defined here once, with its unit and its
sense: what the weight tuning (``wbmc tune``) combines into an objective.

Every score runs headless episodes of a scene (a :class:`~wbmc.sim.Simulation` factory with
the setting applied), in simulated time, deterministic (no randomness anywhere).

==========================  ===========  =======  ================================================
score                       unit         better   definition
==========================  ===========  =======  ================================================
``push_survival``           fraction     higher   the weakest direction's largest survived push on
                                                  the torso, as a fraction of its capture-point
                                                  limit (bisection, :mod:`wbmc.push`)
``step_survival``           fraction     higher   ``push_survival`` with the scene's stepping
                                                  attractor on (feet may step)
``settling_time``           s            lower    after a push of ``settle_push`` of the limit,
                                                  from the front: the time until every |qvel|
                                                  stays below 0.05 (the horizon if never)
``resting_effort``          N^2 m^2      lower    E (Eq. 4) after standing ``settle_s``
``straighten_time``         s            lower    Sec. III (``bent_knees``): the time for the right
                                                  knee to cover 90 % of its travel after the WBMC
                                                  starts (the horizon if never)
``joint_limit_margin``      rad          higher   the closest any joint came to a limit in the
                                                  push-and-settle episode
``peak_torque``             N m          lower    the largest |tau_cmd| in that episode
``fell``                    0 or 1       lower    1 if any episode fell or diverged
==========================  ===========  =======  ================================================
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from wbmc.measures import measures
from wbmc.push import capture_limit, max_impulse, settle
from wbmc.sim import Simulation

SimFactory = Callable[[], Simulation]
REST_QVEL = 0.05  # [rad/s] "settled": every |qvel| below this


@dataclass(frozen=True)
class EpisodeSettings:
    """How the episodes of the scores run (every duration in simulated time)."""

    settle_s: float = 1.0  # standing before anything [s]
    push_directions: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)  # [deg]
    push_s: float = 0.1  # push duration [s]
    bisection_iters: int = 4
    settle_push: float = 0.5  # the settling test's push, as a fraction of the limit
    horizon_s: float = 4.0  # after a push, or after the WBMC starts (Sec. III) [s]


@dataclass
class ScoreContext:
    """The factories of the episodes (the setting applied) and what they found so far."""

    stand: SimFactory
    bent_knees: SimFactory | None = None
    settings: EpisodeSettings = field(default_factory=EpisodeSettings)
    fell: bool = False
    _push_episode: dict[str, float] | None = None


@dataclass(frozen=True)
class Score:
    name: str
    unit: str
    higher_is_better: bool
    doc: str
    fn: Callable[[ScoreContext], float]


def push_survival(ctx: ScoreContext) -> float:
    s = ctx.settings
    ratios = []
    for direction in s.push_directions:
        limit = capture_limit(settle(ctx.stand(), s.settle_s), direction)["limit_Ns"]
        survived, _ = max_impulse(
            ctx.stand, direction, 0.8 * limit, s.bisection_iters, s.push_s, after_s=2.0
        )
        ratios.append(survived / limit)
    return float(min(ratios))


def step_survival(ctx: ScoreContext) -> float:
    """:func:`push_survival` with the scene's stepping attractor on: feet may step,
    survived is no fall, at rest with every foot flat (:func:`wbmc.push.survives_push`)."""
    s = ctx.settings
    ratios = []
    for direction in s.push_directions:
        limit = capture_limit(settle(ctx.stand(), s.settle_s), direction)["limit_Ns"]
        survived, _ = max_impulse(
            ctx.stand, direction, limit, s.bisection_iters, s.push_s, stepping=True
        )  # (at rest 3 s after the push, as the bench: two steps take longer to settle)
        ratios.append(survived / limit)
    return float(min(ratios))


def _push_episode(ctx: ScoreContext) -> dict[str, float]:
    """One push from the front of ``settle_push`` of the limit, then ``horizon_s``: its
    settling time, closest joint-limit approach, peak torque and whether it fell."""
    if ctx._push_episode is not None:
        return ctx._push_episode
    s = ctx.settings
    sim = settle(ctx.stand(), s.settle_s)
    limit = capture_limit(sim, 0.0)["limit_Ns"]
    from wbmc.push import push_body

    sim.add_push(push_body(sim), np.array([s.settle_push * limit / s.push_s, 0.0, 0.0]), s.push_s)
    t0 = sim.time
    lower, upper = sim.robot.q_lower, sim.robot.q_upper
    margin, peak, last_moving = np.inf, 0.0, t0
    while sim.time < t0 + s.push_s + s.horizon_s:
        res = sim.step()
        if res is None:
            ctx.fell = True
            break
        q = res.state.q_joints
        margin = min(margin, float(np.minimum(q - lower, upper - q).min()))
        peak = max(peak, float(np.abs(res.out.tau_cmd).max()))
        if float(np.abs(sim.data.qvel).max()) >= REST_QVEL:
            last_moving = sim.time
    horizon = s.push_s + s.horizon_s
    ctx._push_episode = {
        "settling_time": min(last_moving - t0, horizon) if not ctx.fell else horizon,
        "joint_limit_margin": margin if np.isfinite(margin) else 0.0,
        "peak_torque": peak,
    }
    return ctx._push_episode


def resting_effort(ctx: ScoreContext) -> float:
    sim = settle(ctx.stand(), ctx.settings.settle_s)
    if not sim.status.ok:
        ctx.fell = True
    return float(measures(sim.read_state()).effort)


def straighten_time(ctx: ScoreContext) -> float:
    if ctx.bent_knees is None:
        raise ValueError("straighten_time needs the bent_knees scene")
    sim = ctx.bent_knees()
    knee = sim.robot.joint_names.index(sim.robot.studied_joint)  # COMAN: the right knee
    start, horizon = sim.wbmc_start, sim.wbmc_start + ctx.settings.horizon_s
    q: list[float] = []
    t: list[float] = []
    while sim.time < horizon:
        res = sim.step()
        if res is None:
            ctx.fell = True
            return ctx.settings.horizon_s
        if sim.time >= start:
            q.append(float(res.state.q_joints[knee]))
            t.append(sim.time)
    travel = q[0] - q[-1]
    if travel <= 0:
        return ctx.settings.horizon_s
    reached = np.flatnonzero(np.array(q) <= q[0] - 0.9 * travel)
    return float(t[reached[0]] - start) if reached.size else ctx.settings.horizon_s


SCORES: dict[str, Score] = {
    s.name: s
    for s in (
        Score("push_survival", "fraction", True, "weakest push survived / capture limit",
              push_survival),
        Score("step_survival", "fraction", True,
              "weakest push survived with stepping on / feet-in-place limit", step_survival),
        Score("settling_time", "s", False, "time to rest after a push",
              lambda c: _push_episode(c)["settling_time"]),
        Score("resting_effort", "N^2 m^2", False, "effort E standing", resting_effort),
        Score("straighten_time", "s", False, "Sec. III: 90 % of the knee's travel",
              straighten_time),
        Score("joint_limit_margin", "rad", True, "closest approach to a joint limit",
              lambda c: _push_episode(c)["joint_limit_margin"]),
        Score("peak_torque", "N m", False, "largest |tau_cmd| in the push episode",
              lambda c: _push_episode(c)["peak_torque"]),
        Score("fell", "0 or 1", False, "1 if an episode fell", lambda c: float(c.fell)),
    )
}  # fmt: skip


def evaluate(ctx: ScoreContext, names: Sequence[str]) -> dict[str, float]:
    """The named scores (``fell`` last, after every episode ran)."""
    out = {n: SCORES[n].fn(ctx) for n in names if n != "fell"}
    if "fell" in names:
        out["fell"] = float(ctx.fell)
    return out


__all__ = ["SCORES", "EpisodeSettings", "Score", "ScoreContext", "evaluate"]
