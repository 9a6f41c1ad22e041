"""``wbmc playground``: the browser playground, split by responsibility.

- :mod:`wbmc.app.playground.app`: lifecycle and threads (:class:`Playground`).
- :mod:`wbmc.app.playground.page`: what the views share (:class:`~wbmc.app.playground.page.Page`).
- :mod:`wbmc.app.playground.views`: the page's views, one file each, discovered.
- :mod:`wbmc.app.playground.commands`: validated commands (push, targets, parameters, scenes).
- :mod:`wbmc.app.playground.stream`: the Rerun stream fed from the loop thread.
- :mod:`wbmc.app.playground.robot_scene`: a robot given as a model file (``--model``, ``--robot``):
  the scene ``wbmc init`` writes for it, in the app's temp folder.
- helpers of the views: :mod:`~wbmc.app.playground.panels` (attractor controls from the
  registry), :mod:`~wbmc.app.playground.board` (the board's looks),
  :mod:`~wbmc.app.playground.plots` (plot data, projection bars),
  :mod:`~wbmc.app.playground.torque_view` (rings' and arrows' geometry),
  :mod:`~wbmc.app.playground.explain` (the page's explanations).
"""

from wbmc.app.playground.app import Playground, PlaygroundConfig, main_playground
from wbmc.app.playground.commands import PUSH_DIRECTIONS

__all__ = ["PUSH_DIRECTIONS", "Playground", "PlaygroundConfig", "main_playground"]
