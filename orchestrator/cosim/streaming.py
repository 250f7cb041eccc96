"""Reductions of signals that arrive batch by batch, with the answers of the whole-array ones.

:class:`PairwiseSum` sums float64 values fed in pieces in numpy's own order (pairwise
summation over blocks of at most 128 values, eight running sums in a block), so its total has
the bits of ``numpy.sum`` of all the values at once; :class:`CommonTimes` pairs the rows of two
channels at the times both logged, as ``numpy.intersect1d`` of their whole time columns does;
:class:`Envelope` keeps a signal's minimum and maximum per pixel column of a plot, so that a
figure of millions of points is drawn from a few thousand and its peaks stay visible.
"""

from __future__ import annotations

import numpy as np

_BLOCK = 128  # numpy's PW_BLOCKSIZE: a block of at most this many values is summed in one go
_LANES = 8  # running sums in a block


def _leaf_sizes(n: int, out: list) -> None:
    if n <= _BLOCK:
        out.append(n)
        return
    half = n // 2
    half -= half % _LANES
    _leaf_sizes(half, out)
    _leaf_sizes(n - half, out)


def _leaf_sums(blocks: np.ndarray) -> np.ndarray:
    """The sums of the rows of ``blocks`` (``(k, m)``), each as numpy sums a block of m values."""
    k, m = blocks.shape
    if m < _LANES:
        total = np.zeros(k)
        for i in range(m):
            total = total + blocks[:, i]
        return total
    lanes = blocks[:, :_LANES].copy()
    full = m - m % _LANES
    for i in range(_LANES, full, _LANES):
        lanes += blocks[:, i : i + _LANES]
    total = ((lanes[:, 0] + lanes[:, 1]) + (lanes[:, 2] + lanes[:, 3])) + (
        (lanes[:, 4] + lanes[:, 5]) + (lanes[:, 6] + lanes[:, 7])
    )
    for i in range(full, m):
        total = total + blocks[:, i]
    return total


class PairwiseSum:
    """The sum of ``n`` float64 values given in pieces, added in numpy's pairwise order.

    Memory: one float per block of 64 to 128 values and less than a block of values held back
    (a simulated hour at 1 ms: 0.4 MB). :meth:`total` is ``numpy.sum`` of the values joined, to
    the last bit; it needs the count ``n`` in advance, since the blocks depend on it.
    """

    def __init__(self, n: int):
        sizes: list[int] = []
        _leaf_sizes(n, sizes)
        self.n = n
        self.count = 0
        self._sizes = np.asarray(sizes, dtype=np.int64)
        self._ends = np.cumsum(self._sizes)
        self._sums = np.zeros(len(sizes))
        self._done = 0  # blocks summed
        self._held = np.zeros(0)  # values of the block in progress

    def add(self, values) -> None:
        """Add the next values (in order)."""
        values = np.asarray(values, dtype=np.float64).ravel()
        self.count += len(values)
        if self.count > self.n:
            raise ValueError(f"more than the {self.n} values announced")
        values = np.concatenate([self._held, values]) if len(self._held) else values
        consumed = int(self._ends[self._done - 1]) if self._done else 0
        last = int(np.searchsorted(self._ends, consumed + len(values), side="right"))
        if last > self._done:
            sizes = self._sizes[self._done : last]
            starts = self._ends[self._done : last] - sizes - consumed
            for size in np.unique(sizes).tolist():
                which = np.flatnonzero(sizes == size)
                blocks = values[starts[which][:, None] + np.arange(size)]
                self._sums[self._done + which] = _leaf_sums(blocks)
            self._held = values[int(self._ends[last - 1]) - consumed :]
            self._done = last
        else:
            self._held = values

    def total(self) -> float:
        """The sum, once all ``n`` values have been added."""
        if self.count != self.n:
            raise ValueError(f"{self.count} values added of the {self.n} announced")
        sums = iter(self._sums.tolist())

        def combine(n: int) -> float:
            if n <= _BLOCK:
                return next(sums)
            half = n // 2
            half -= half % _LANES
            return combine(half) + combine(n - half)

        return combine(self.n) if self.n else 0.0


class CommonTimes:
    """The rows of two channels at the simulated times both logged, fed batch by batch.

    Each channel's times increase; :meth:`feed` takes the next columns of either (``{"t": ...,
    name: ...}``) and returns ``(times, first, second)`` for the times now known to be common
    or not (rows past the earlier channel's last time wait for the next batch); :meth:`finish`
    the rest. Joined, the pieces equal ``numpy.intersect1d`` of the whole time columns.
    """

    def __init__(self, time_field: str = "t"):
        self._held = _HeldRows((0, 1), time_field)

    def feed(self, first: dict | None, second: dict | None) -> tuple:
        horizon = self._held.hold({i: c for i, c in enumerate((first, second)) if c is not None})
        return self._empty() if horizon is None else self._match(horizon)

    def finish(self) -> tuple:
        return self._match(np.inf) if self._held.every_channel_held() else self._empty()

    def _empty(self) -> tuple:
        return np.zeros(0), None, None

    def _match(self, horizon: float) -> tuple:
        parts, t = self._held.cut(horizon), self._held.t
        times, at_first, at_second = np.intersect1d(parts[0][t], parts[1][t], assume_unique=True, return_indices=True)
        return (
            times,
            {k: v[at_first] for k, v in parts[0].items()},
            {k: v[at_second] for k, v in parts[1].items()},
        )


class _HeldRows:
    """Per channel, the rows fed but not given out yet; given out up to a time horizon, past
    which a later batch may still bring rows of an earlier time on another channel."""

    def __init__(self, names, time_field: str):
        self.t = time_field
        self._held: dict = dict.fromkeys(names)

    def hold(self, batch: dict) -> float | None:
        """Keep ``batch``'s rows (channel -> columns); the horizon, the earliest of the channels'
        last times, once every channel has rows held (None before)."""
        for name, columns in batch.items():
            if name in self._held and len(columns[self.t]):
                held = self._held[name]
                self._held[name] = columns if held is None else {k: np.concatenate([held[k], columns[k]]) for k in held}
        if not self.every_channel_held():
            return None
        return min(float(h[self.t][-1]) for h in self._held.values())

    def every_channel_held(self) -> bool:
        return bool(self._held) and all(h is not None for h in self._held.values())

    def cut(self, horizon: float) -> dict:
        """Channel -> its held rows up to ``horizon`` (channels with none left out); the rest stays."""
        parts = {}
        for name, held in self._held.items():
            if held is None:
                continue
            cut = int(np.searchsorted(held[self.t], horizon, side="right"))
            parts[name] = {k: v[:cut] for k, v in held.items()}
            rest = {k: v[cut:] for k, v in held.items()}
            self._held[name] = rest if len(rest[self.t]) else None
        return parts


class Envelope:
    """A signal's minimum and maximum per pixel column over ``[start, stop]``, fed batch by batch.

    Drawn as the polyline through each column's minimum and maximum (:meth:`line`), a plot of
    millions of points looks as the plot of every point does at that width, peaks included.
    A column without values is left out; a signal of fewer points than columns is kept whole.
    """

    def __init__(self, start: float, stop: float, pixels: int = 2000):
        self.start, self.stop, self.pixels = float(start), float(stop), int(pixels)
        self._low = np.full(self.pixels, np.inf)
        self._high = np.full(self.pixels, -np.inf)
        self._low_t = np.full(self.pixels, np.nan)
        self._high_t = np.full(self.pixels, np.nan)
        self._points: list[tuple[np.ndarray, np.ndarray]] = []
        self._count = 0

    def add(self, times, values) -> None:
        times, values = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
        if not len(times):
            return
        self._count += len(times)
        if self._count <= 2 * self.pixels:  # few points: every one is drawn
            self._points.append((times, values))
        else:
            self._points.clear()
        span = self.stop - self.start
        column = (
            np.clip(((times - self.start) / span * self.pixels).astype(np.int64), 0, self.pixels - 1)
            if span > 0
            else np.zeros(len(times), dtype=np.int64)
        )
        finite = np.isfinite(values)
        column, times, values = column[finite], times[finite], values[finite]
        order = np.lexsort((values, column))  # per column, its values ascending
        column, times, values = column[order], times[order], values[order]
        first = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])
        last = np.r_[first[1:] - 1, len(column) - 1]
        for index, pick, stored, stored_t, better in (
            (first, first, self._low, self._low_t, np.less),
            (last, last, self._high, self._high_t, np.greater),
        ):
            col = column[index]
            take = better(values[pick], stored[col])
            stored[col[take]] = values[pick][take]
            stored_t[col[take]] = times[pick][take]

    def line(self) -> tuple[np.ndarray, np.ndarray]:
        """``(times, values)`` to draw: every point if there are few, else per column its
        minimum and maximum in the order they occur."""
        if self._points and self._count <= 2 * self.pixels:
            return np.concatenate([t for t, _ in self._points]), np.concatenate([v for _, v in self._points])
        seen = np.isfinite(self._low)
        low_first = self._low_t[seen] <= self._high_t[seen]
        first_t = np.where(low_first, self._low_t[seen], self._high_t[seen])
        first_v = np.where(low_first, self._low[seen], self._high[seen])
        second_t = np.where(low_first, self._high_t[seen], self._low_t[seen])
        second_v = np.where(low_first, self._high[seen], self._low[seen])
        return np.column_stack([first_t, second_t]).ravel(), np.column_stack([first_v, second_v]).ravel()


class UnionTimes:
    """The rows of several channels on the union of their times, fed batch by batch.

    :meth:`feed` takes the next columns of any channels (``name -> {"t": ..., ...}``) and returns
    ``(times, {name: (rows, columns)})`` for the times no later batch can add to (up to the
    earliest of the channels' last times; a channel that has not logged yet holds everything
    back): ``rows`` are the positions in ``times`` of that channel's values. :meth:`finish` gives
    the rest. Every channel's times increase.
    """

    def __init__(self, names, time_field: str = "t"):
        self._held = _HeldRows(names, time_field)

    def feed(self, batch: dict) -> tuple:
        horizon = self._held.hold(batch)
        return (np.zeros(0), {}) if horizon is None else self._match(horizon)

    def finish(self) -> tuple:
        return self._match(np.inf)

    def _match(self, horizon: float) -> tuple:
        parts, t = self._held.cut(horizon), self._held.t
        if not parts:
            return np.zeros(0), {}
        times = np.unique(np.concatenate([columns[t] for columns in parts.values()]))
        return times, {name: (np.searchsorted(times, columns[t]), columns) for name, columns in parts.items()}
