"""Scene files: one TOML file per experiment, validated into a :class:`Scene`, built into a
:class:`~wbmc.sim.Simulation`.

- :mod:`wbmc.scene.schema`: errors naming the field, the model's names, the attractor tables
  generated from the attractor classes' parameter metadata; every value is checked by a rule
  of :mod:`wbmc.validation`.
- :mod:`wbmc.scene.events`: the timed events, each type one module of the package with a
  class that parses and applies itself, registered by being defined (:func:`event_types`).
- :mod:`wbmc.scene.loader`: the file format (see its docstring for an example) and
  :func:`load_scene` (a regular file of at most 1 MiB; ``models``, a :class:`ModelPolicy`:
  which MJCF files the scene may name: any for the user's own scenes, only the models the
  server offers for one from a browser).
- :mod:`wbmc.scene.posture`: the starting posture (``keyframe``, ``initial_q``,
  ``base_height``; none of them: the model's ``qpos0``).
- :mod:`wbmc.scene.build`: :func:`simulation_from_scene`.
- :mod:`wbmc.scene.writer`: :func:`scene_text`, a running simulation's settings as a scene
  file.

Scenes with a ``preset`` label are the preset buttons (:func:`list_presets`).

This package imports neither viser nor rerun.
"""

from wbmc.controller import HoldGains
from wbmc.scene.build import default_robot, simulation_from_scene, site_positions
from wbmc.scene.events import (
    EVENT_TYPES,
    HoldEvent,
    KnownForceEvent,
    MoveTargetEvent,
    PushEvent,
    SceneEvent,
    SetWeightEvent,
    StartWbmcEvent,
    SwitchEvent,
    event_types,
)
from wbmc.scene.loader import (
    DEFAULT_SCENE,
    PRESET_MAX_CHARS,
    SCENE_FILE_MAX_BYTES,
    SCENES_DIR,
    Scene,
    list_presets,
    list_scenes,
    load_scene,
    parse_scene,
    parse_scene_text,
    read_scene_file,
    resolve_scene,
    too_large,
)
from wbmc.scene.schema import (
    AttractorConfig,
    ModelInfo,
    ModelPolicy,
    SceneError,
    attractor_checkers,
    default_model_info,
    format_path,
)
from wbmc.scene.writer import scene_text

__all__ = [
    "DEFAULT_SCENE",
    "EVENT_TYPES",
    "PRESET_MAX_CHARS",
    "SCENES_DIR",
    "SCENE_FILE_MAX_BYTES",
    "AttractorConfig",
    "HoldEvent",
    "HoldGains",
    "KnownForceEvent",
    "ModelInfo",
    "ModelPolicy",
    "MoveTargetEvent",
    "PushEvent",
    "Scene",
    "SceneError",
    "SceneEvent",
    "SetWeightEvent",
    "StartWbmcEvent",
    "SwitchEvent",
    "attractor_checkers",
    "default_robot",
    "default_model_info",
    "event_types",
    "format_path",
    "list_presets",
    "list_scenes",
    "load_scene",
    "parse_scene",
    "parse_scene_text",
    "read_scene_file",
    "resolve_scene",
    "scene_text",
    "simulation_from_scene",
    "site_positions",
    "too_large",
]
