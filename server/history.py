"""What a session remembers of its run for the lesson's checks (server/grading.py).

Only the signal columns that some task's check reads are kept (``Check.needs``), one
sample every ``decimation`` steps of the run since the last reset, in one preallocated
array: memory is bounded by ``capacity`` samples whatever a student does. When the run
outlives the capacity, the oldest tenth is dropped (a check of a window that old then
says there are no samples in it). Live sessions and headless runs (the self-test of
``adaptlab check``, a predict's truth, the replay of an evidence) record through the
same class with the same decimation, so a check sees the same numbers in both.

Memory: (capacity, 1 + n_columns) float64, e.g. 120 s at 200 Hz with 6 columns is
24,000 x 7 x 8 B = 1.3 MB.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from adaptlab.sim.simulate import Simulation

CHECK_HZ = 200.0
"""Samples per simulated second kept for the checks [Hz]: 5 samples per 40 Hz
oscillation, well above the arms' bandwidth; max/min of a window may miss a peak
between two samples by less than the change over 5 ms."""

HISTORY_S = 120.0
"""Simulated seconds of history a session keeps at most [s]."""

Need = tuple[str, str, int]
"""(run, signal name, column) of a signal column a check reads."""


class History:
    """Decimated samples of the ``needs`` columns of each run's ``step`` blocks.

    needs : the (run, signal, column) triples to keep; sims : the runs (for the column
    layout of their blocks); decimation : keep the rows whose step index is a multiple;
    capacity : samples kept at most.
    """

    def __init__(
        self,
        needs: Iterable[Need],
        sims: Mapping[str, Simulation],
        decimation: int,
        capacity: int,
    ) -> None:
        self.needs: list[Need] = sorted(set(needs))
        self.decimation = max(1, int(decimation))
        self.capacity = max(16, int(capacity))
        # Per run: (column of the history, column of that run's block).
        self._columns: dict[str, list[tuple[int, int]]] = {}
        self._index: dict[Need, int] = {}
        for i, (run, signal, column) in enumerate(self.needs):
            spec = sims[run].signals[signal]
            self._columns.setdefault(run, []).append((i + 1, spec.start + column))
            self._index[(run, signal, column)] = i + 1
        self._data = np.empty((self.capacity if self.needs else 0, 1 + len(self.needs)))
        self.size = 0
        self.dropped_before = 0.0  # [s] samples before this time were dropped

    @property
    def nbytes(self) -> int:
        return int(self._data.nbytes)

    def clear(self) -> None:
        """Forget everything (a reset); the memory is kept for the next run."""
        self.size = 0
        self.dropped_before = 0.0

    def record(self, blocks: Mapping[str, np.ndarray], first_row: int, k: int) -> None:
        """Keep the decimated rows of ``blocks[run][:k]``, whose first row is step
        ``first_row`` since the reset (column 0 of a block is t [s])."""
        if not self.needs or k <= 0:
            return
        piece = self.decimation * (self.capacity // 2)
        if k > piece:  # more than half the capacity at once: in pieces, oldest first
            for offset in range(0, k, piece):
                part = {run: block[offset : offset + piece] for run, block in blocks.items()}
                self.record(part, first_row + offset, min(piece, k - offset))
            return
        start = (-first_row) % self.decimation
        if start >= k:
            return
        rows = slice(start, k, self.decimation)
        any_run = next(iter(self._columns))
        t = blocks[any_run][rows, 0]
        n = t.shape[0]
        if self.size + n > self.capacity:
            self._drop(self.size + n - self.capacity)
        at = slice(self.size, self.size + n)
        self._data[at, 0] = t
        for run, columns in self._columns.items():
            block = blocks[run]
            for mine, theirs in columns:
                self._data[at, mine] = block[rows, theirs]
        self.size += n

    def _drop(self, at_least: int) -> None:
        keep_from = min(self.size, max(at_least, self.capacity // 10))
        kept = self.size - keep_from
        self._data[:kept] = self._data[keep_from : self.size]
        self.size = kept
        self.dropped_before = float(self._data[0, 0]) if kept else self.dropped_before

    def series(self, run: str, signal: str, column: int) -> tuple[np.ndarray, np.ndarray]:
        """(t (N,) [s], x (N,)) of one kept column since the reset (views, do not write)."""
        index = self._index[(run, signal, column)]
        return self._data[: self.size, 0], self._data[: self.size, index]
