"""``wbmc playground``: the browser playground, split by responsibility.

- :mod:`app.playground.app`: lifecycle and threads (:class:`Playground`).
- :mod:`app.playground.page`: what the views share (:class:`~app.playground.page.Page`).
- :mod:`app.playground.views`: the page's views, one file each, discovered.
- :mod:`app.playground.commands`: validated commands (push, targets, parameters, scenes).
- :mod:`app.playground.stream`: the Rerun stream fed from the loop thread.
- :mod:`app.playground.robot_scene`: a robot given as a model file (``--model``, ``--robot``):
  the scene ``wbmc init`` writes for it, in the app's temp folder.
- helpers of the views: :mod:`~app.playground.panels` (attractor controls from the registry),
  :mod:`~app.playground.board` (the board's looks), :mod:`~app.playground.plots` (plot data,
  projection bars), :mod:`~app.playground.torque_view` (rings' and arrows' geometry),
  :mod:`~app.playground.explain` (the page's explanations).
"""

from app.playground.app import Playground, PlaygroundConfig, main_playground
from app.playground.commands import PUSH_DIRECTIONS

__all__ = ["PUSH_DIRECTIONS", "Playground", "PlaygroundConfig", "main_playground"]
