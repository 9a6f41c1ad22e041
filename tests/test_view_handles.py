"""What the views share is declared: each view's class names (typed annotations) what it offers
the others, another view reaches it by class (``page.view(Board)``), every hook the page calls
is a method of ``View`` with a default that does nothing, and ``page.gui`` only reads the
declared handles under the names tests and benchmarks use."""

from __future__ import annotations

import inspect
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from helpers import running_playground
from wbmc.app.playground import Playground
from wbmc.app.playground.handles import GuiHandles
from wbmc.app.playground.views import View, registered, view_classes
from wbmc.app.playground.views.board import Board
from wbmc.app.playground.views.push import Push

VIEWS = Path(__file__).resolve().parents[1] / "app" / "playground" / "views"
HOOKS = ("build", "producers", "on_robot", "on_reset", "observe", "draw", "on_click")
HOOKS += ("status_lines",)
MAY_BE_NONE = {"presets", "upload", "rerun", "angle_plot"}  # absent by design here


@pytest.fixture(scope="module")
def app() -> Iterator[Playground]:
    with running_playground() as playground:
        yield playground


def test_no_view_pokes_a_shared_namespace_or_looks_another_up_by_name() -> None:
    for path in sorted(VIEWS.glob("*.py")):
        text = path.read_text()
        assert "page.gui" not in text, path.name
        assert not re.search(r"\.view\(\s*[\"']", text), path.name  # page.view("board")
        assert not re.search(r"getattr\([^)]*on_", text), path.name
        assert not re.search(r"\bpage\.[a-z_]+\s*=[^=]", text), path.name  # page.x = ...


def test_every_hook_is_declared_on_view_and_does_nothing_by_default() -> None:
    for hook in HOOKS:
        assert callable(getattr(View, hook, None)), hook
    with registered():

        class Bare(View):
            name = "bare_for_hooks"

        bare = Bare(page=None)  # type: ignore[arg-type]
        bare.build()
        bare.on_click("base", np.zeros(3))
        assert bare.producers() == {} and bare.status_lines() == []


def test_every_declared_handle_is_there_after_build(app: Playground) -> None:
    page = app.page
    for cls in view_classes():
        view = page.view(cls)
        assert view is page.views[cls.name] and isinstance(view, cls)
        own = inspect.get_annotations(cls)
        for name in own:
            if name in ("name", "order", "period_s"):
                continue
            assert hasattr(view, name), f"{cls.__name__}.{name} declared but not set"


def test_page_gui_reads_the_declared_handles(app: Playground) -> None:
    gui = app.gui
    assert isinstance(gui, GuiHandles)
    names = [n for n, v in inspect.getmembers(GuiHandles) if isinstance(v, property)]
    assert len(names) >= 40
    for name in names:
        value = getattr(gui, name)
        assert value is not None or name in MAY_BE_NONE, name
    assert gui.push_mag is app.page.view(Push).mag
    assert gui.weight is app.page.view(Board).weight and "mom_j" in gui.weight
    with pytest.raises(AttributeError):
        gui.push_mag = None  # type: ignore[misc]  # read-only: nothing is stored there


def test_a_view_the_page_has_not_is_a_key_error_naming_it(app: Playground) -> None:
    with registered():

        class Missing(View):
            name = "missing_for_lookup"

        with pytest.raises(KeyError, match="Missing"):
            app.page.view(Missing)


def test_a_click_reaches_every_view_through_its_declared_hook(app: Playground) -> None:
    seen: list[str] = []
    views = list(app.page.views.values())
    try:
        for v in views:
            v.on_click = lambda body, ray, v=v: seen.append(v.name)  # type: ignore[method-assign]
        app.page.click("base", (1.0, 0.0, 0.0))
    finally:
        for v in views:
            del v.on_click  # the class's own again
    assert seen == [v.name for v in views]
