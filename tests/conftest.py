from __future__ import annotations

import numpy as np
import pytest

from wbmc.model import Coman, load_coman


@pytest.fixture(scope="session")
def coman() -> Coman:
    return load_coman()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
