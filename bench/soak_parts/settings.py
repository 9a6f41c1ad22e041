"""The soak's plan: sampling periods, how often clients act, the actions' weights and the
deliberately bad values."""

from __future__ import annotations

import math

from wbmc.attractors import Attractor

SAMPLE_PERIOD_S = 5.0
ROW_PERIOD_S = 30.0
WARMUP_S = 30.0
MONITOR_PERIOD_S = 0.05
BIG_ACTION_S = (10.0, 20.0)  # a scene switch or reset every 10-20 s per client
ACTION_RATE_HZ = (3.0, 5.0)  # per client
NAN, INF = float("nan"), float("inf")

# Weights of the ordinary actions (the scene switch / reset is scheduled separately).
ACTIONS: dict[str, float] = {
    "weight": 24.0,
    "enabled": 9.0,
    "param": 20.0,
    "choice": 4.0,
    "vector": 4.0,
    "drag": 12.0,
    "release": 3.0,
    "push": 6.0,
    "pause_step": 1.0,
    "bad": 8.0,
}
# Deliberately bad values; each must be refused (a notice, the old value kept).
BAD_KINDS = (
    "weight_nan",  # weight slider NaN
    "weight_inf",  # weight slider +inf
    "weight_range",  # weight slider log10 in [2, 4], above the slider's [-3, 1]
    "weight_overflow",  # weight slider 400: 10 ** 400 does not fit a float
    "param_nan",  # a number slider NaN
    "param_inf",  # a number slider +-inf
    "param_range",  # a number slider above its maximum or below its minimum
    "vector_nan",  # v_ref / l_ref with a NaN component
    "vector_range",  # v_ref / l_ref beyond its bound
    "choice_bogus",  # a dropdown (reading / form) set to an option it does not offer
    "push_nan",  # push force NaN or duration inf
    "push_range",  # push force 1e4 N, duration 0 s or 10 s
    "target_nan",  # a gizmo dragged to a NaN position (message path, asynchronous)
    "target_far",  # a gizmo dragged 50 m away (message path, asynchronous)
    "scene_bogus",  # the scene dropdown set to a scene that does not exist
)
ASYNC_BAD = ("target_nan", "target_far")  # refused in viser's thread pool: counted in totals

_WEIGHT = next(p for p in Attractor.params() if p.name == "weight")
WEIGHT_LOG10_RANGE = tuple(math.log10(x) for x in _WEIGHT.gui_range)  # the weight slider's range
