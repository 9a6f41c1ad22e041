"""The compiled tick's per-attractor torques as a mapping over the rows the C++ call wrote."""

from __future__ import annotations

from collections.abc import Iterator, Mapping

import numpy as np


class TorqueRows(Mapping[str, np.ndarray]):
    """``{attractor name: weighted torque (n)}`` over the rows the C++ call wrote: a row view
    is made when read, not every tick."""

    __slots__ = ("_index", "_rows")

    def __init__(self, index: dict[str, int], rows: np.ndarray) -> None:
        self._index = index
        self._rows = rows

    def __getitem__(self, name: str) -> np.ndarray:
        return self._rows[self._index[name]]

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)

    def __repr__(self) -> str:
        return repr(dict(self))

    def copied(self) -> dict[str, np.ndarray]:
        """``dict(self)`` with copies: rows of one copy of the rows (a snapshot's)."""
        rows = self._rows.copy()
        return {name: rows[i] for name, i in self._index.items()}
