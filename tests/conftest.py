from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from helpers import running_playground

from wbmc.model import Robot, load_robot


@pytest.fixture(scope="session")
def robot() -> Robot:
    return load_robot()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def app() -> Iterator[Any]:
    """The playground on its default scene (stand), Rerun off, on a free loopback port:
    serving its page and stepping. One per test module (its GUI state is shared by the
    module's tests, as browsers share one robot), stopped after the module."""
    with running_playground(min_sim_time=0.2) as playground:
        yield playground
