"""``wbmc playground``: the browser playground, split by responsibility.

- :mod:`app.playground.app`: lifecycle and threads (:class:`Playground`).
- :mod:`app.playground.commands`: validated commands (push, targets, parameters, scenes).
- :mod:`app.playground.panels`: the attractor panels, generated from the attractor registry.
- :mod:`app.playground.render`: rendering from snapshots (robot, overlays, gizmos, status).
"""

from app.playground.app import Playground, PlaygroundConfig, main_playground
from app.playground.commands import PUSH_DIRECTIONS

__all__ = ["PUSH_DIRECTIONS", "Playground", "PlaygroundConfig", "main_playground"]
