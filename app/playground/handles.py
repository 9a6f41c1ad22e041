"""The page's GUI handles under the names tests and benchmarks use (``app.gui.push_mag``).

Nothing is stored here: each name is a read-only, typed property reading what a view declares
it offers (``page.view(Push).mag``), so a handle a view makes again (the board's rows on a new
attractor set, the plot shown) is always the current one. The views themselves reach each other
by class (:meth:`~wbmc.app.playground.page.Page.view`), never through this.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from wbmc.app.playground.views.board import Board
from wbmc.app.playground.views.compare import Compare
from wbmc.app.playground.views.contact_arrows import ContactArrows
from wbmc.app.playground.views.details import Details
from wbmc.app.playground.views.joint_plot import JointPlot
from wbmc.app.playground.views.measures_plot import MeasuresPlot
from wbmc.app.playground.views.overlays import Overlays
from wbmc.app.playground.views.presets import Presets
from wbmc.app.playground.views.projection import Projection
from wbmc.app.playground.views.push import Push
from wbmc.app.playground.views.realism import Realism
from wbmc.app.playground.views.rerun import Rerun
from wbmc.app.playground.views.simulation import Simulation
from wbmc.app.playground.views.status import Status
from wbmc.app.playground.views.stepping import Stepping
from wbmc.app.playground.views.timeline import Timeline
from wbmc.app.playground.views.torque_rings import TorqueRings

if TYPE_CHECKING:
    import viser
    from wbmc.app.playground.page import Page


class GuiHandles:
    """The handles of one page by name (see the module docstring)."""

    def __init__(self, page: Page) -> None:
        self._page = page

    # --- status, board, compare ---------------------------------------------------------
    @property
    def status(self) -> viser.GuiMarkdownHandle:
        return self._page.view(Status).line

    @property
    def board_editing(self) -> viser.GuiMarkdownHandle:
        return self._page.view(Board).editing_line

    @property
    def weight(self) -> dict[str, viser.GuiSliderHandle[float]]:
        return self._page.view(Board).weight

    @property
    def enabled(self) -> dict[str, viser.GuiCheckboxHandle]:
        return self._page.view(Board).enabled

    @property
    def compare(self) -> viser.GuiButtonHandle:
        return self._page.view(Compare).start

    @property
    def board_edits(self) -> viser.GuiDropdownHandle[str]:
        return self._page.view(Compare).switch

    @property
    def compare_readout(self) -> viser.GuiMarkdownHandle:
        return self._page.view(Compare).readout

    @property
    def keep_a(self) -> viser.GuiButtonHandle:
        return self._page.view(Compare).keep_a

    @property
    def keep_b(self) -> viser.GuiButtonHandle:
        return self._page.view(Compare).keep_b

    # --- presets, simulation, timeline, realism -------------------------------------------
    @property
    def presets(self) -> viser.GuiButtonGroupHandle | None:
        return self._page.view(Presets).buttons

    @property
    def save(self) -> viser.GuiButtonHandle:
        return self._page.view(Presets).save

    @property
    def upload(self) -> viser.GuiUploadButtonHandle | None:
        return self._page.view(Presets).upload

    @property
    def scene(self) -> viser.GuiDropdownHandle[str]:
        return self._page.view(Simulation).scene

    @property
    def speed(self) -> viser.GuiSliderHandle[float]:
        return self._page.view(Simulation).speed

    @property
    def pause(self) -> viser.GuiButtonHandle:
        return self._page.view(Simulation).pause

    @property
    def resume(self) -> viser.GuiButtonHandle:
        return self._page.view(Simulation).resume

    @property
    def step1(self) -> viser.GuiButtonHandle:
        return self._page.view(Simulation).step1

    @property
    def step(self) -> viser.GuiButtonHandle:
        return self._page.view(Simulation).step

    @property
    def reset(self) -> viser.GuiButtonHandle:
        return self._page.view(Simulation).reset

    @property
    def timeline(self) -> viser.GuiSliderHandle[float]:
        return self._page.view(Timeline).slider

    @property
    def resume_here(self) -> viser.GuiButtonHandle:
        return self._page.view(Timeline).resume

    @property
    def timeline_readout(self) -> viser.GuiMarkdownHandle:
        return self._page.view(Timeline).readout

    @property
    def realism(self) -> dict[str, viser.GuiSliderHandle[float]]:
        return self._page.view(Realism).handles

    # --- push, stepping -----------------------------------------------------------------
    @property
    def push_mag(self) -> viser.GuiSliderHandle[float]:
        return self._page.view(Push).mag

    @property
    def push_dur(self) -> viser.GuiSliderHandle[float]:
        return self._page.view(Push).dur

    @property
    def push(self) -> viser.GuiButtonGroupHandle:
        return self._page.view(Push).buttons

    @property
    def click(self) -> viser.GuiDropdownHandle[str]:
        return self._page.view(Push).click

    @property
    def stepping(self) -> viser.GuiCheckboxHandle:
        return self._page.view(Stepping).switch

    @property
    def stepping_readout(self) -> viser.GuiMarkdownHandle:
        return self._page.view(Stepping).text

    # --- torque view, plots, details, overlays, rerun -------------------------------------
    @property
    def torque(self) -> viser.GuiDropdownHandle[str]:
        return self._page.view(TorqueRings).mode

    @property
    def legend(self) -> viser.GuiHtmlHandle:
        return self._page.view(TorqueRings).legend

    @property
    def contact_forces(self) -> viser.GuiCheckboxHandle:
        return self._page.view(ContactArrows).show

    @property
    def joint(self) -> viser.GuiDropdownHandle[str]:
        return self._page.view(JointPlot).joint

    @property
    def joint_plot(self) -> viser.GuiUplotHandle | None:
        return self._page.view(JointPlot).plot

    @property
    def angle_plot(self) -> viser.GuiUplotHandle | None:
        return self._page.view(JointPlot).angle_plot

    @property
    def measures_plot(self) -> viser.GuiUplotHandle:
        return self._page.view(MeasuresPlot).plot

    @property
    def projection_of(self) -> viser.GuiDropdownHandle[str]:
        return self._page.view(Projection).of

    @property
    def projection(self) -> viser.GuiHtmlHandle:
        return self._page.view(Projection).bars

    @property
    def params(self) -> dict[tuple[str, str], Any]:
        return self._page.view(Details).params

    @property
    def show_overlays(self) -> viser.GuiCheckboxHandle:
        return self._page.view(Overlays).show

    @property
    def show_contacts(self) -> viser.GuiCheckboxHandle:
        return self._page.view(Overlays).show_contacts

    @property
    def shadows(self) -> viser.GuiCheckboxHandle:
        return self._page.view(Overlays).shadows

    @property
    def rerun(self) -> viser.GuiFolderHandle | None:
        return self._page.view(Rerun).folder
