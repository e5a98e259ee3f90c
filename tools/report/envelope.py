"""A run's time series for a figure, in memory bounded whatever the run's length.

``Envelope(n, bins)`` takes ``n`` series sampled together, block by block (``add(t, v)``,
``v`` of shape (n, m)), and keeps for each at most ``2 bins`` bins of ``width`` consecutive
samples: their minimum and maximum (NaN ignored; a bin of NaN only is NaN, a gap in the
line) and the time of the bin's first sample. The width starts at one sample, so a run of up
to ``2 bins`` samples is kept exactly; when the bins are full and a sample needs a new one,
neighbours are merged in pairs and the width doubles. Drawn as min, max, min, max, ...
(``points``), the line covers every sample's value at the figure's resolution (a spike
stays visible), with at most ``4 bins`` points; ``bins`` gives each bin's minimum and
maximum apart (the worst of a code per bin: its maximum). Memory: ``n`` x ``2 bins`` x 3
numbers, plus one partial bin.
"""

from __future__ import annotations

import numpy as np

DEFAULT_BINS = 2048  # figures are ~700 px wide: 4096 min/max pairs at most


class Envelope:
    def __init__(self, n: int, bins: int = DEFAULT_BINS) -> None:
        self.n, self.cap = n, 2 * bins
        self.lo = np.empty((n, self.cap))
        self.hi = np.empty((n, self.cap))
        self.t = np.empty(self.cap)
        self.count = 0  # full bins
        self.width = 1  # [samples] per bin
        self.samples = 0
        # the bin being filled: its first time, samples so far, running min and max
        self._pt, self._pn = 0.0, 0
        self._plo, self._phi = np.empty(n), np.empty(n)

    def add(self, t: np.ndarray, v: np.ndarray) -> None:
        """The next ``m`` samples: times ``t`` (m,), values ``v`` (n, m)."""
        t = np.asarray(t, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64).reshape(self.n, -1)
        self.samples += t.size
        i, m = 0, t.size
        while i < m:
            if not self._pn and self.count == self.cap:  # full: merged before a new bin only
                self._merge()
            if self._pn or m - i < self.width:  # fill the partial bin
                take = min(self.width - self._pn, m - i)
                self._fill(t[i], v[:, i : i + take])
                i += take
                if self._pn == self.width:
                    self._push(self._pt, self._plo, self._phi)
                    self._pn = 0
                continue
            w = self.width
            nb = min((m - i) // w, self.cap - self.count)
            block = v[:, i : i + nb * w].reshape(self.n, nb, w)
            c = self.count
            self.lo[:, c : c + nb] = np.fmin.reduce(block, axis=2)
            self.hi[:, c : c + nb] = np.fmax.reduce(block, axis=2)
            self.t[c : c + nb] = t[i : i + nb * w : w]
            self.count += nb
            i += nb * w

    def _fill(self, t0: float, v: np.ndarray) -> None:
        lo, hi = np.fmin.reduce(v, axis=1), np.fmax.reduce(v, axis=1)
        if self._pn == 0:
            self._pt = float(t0)
            self._plo[:], self._phi[:] = lo, hi
        else:
            np.fmin(self._plo, lo, out=self._plo)
            np.fmax(self._phi, hi, out=self._phi)
        self._pn += v.shape[1]

    def _push(self, t0: float, lo: np.ndarray, hi: np.ndarray) -> None:
        c = self.count
        self.lo[:, c], self.hi[:, c], self.t[c] = lo, hi, t0
        self.count += 1

    def _merge(self) -> None:
        half = self.cap // 2
        self.lo[:, :half] = np.fmin(self.lo[:, 0::2], self.lo[:, 1::2])
        self.hi[:, :half] = np.fmax(self.hi[:, 0::2], self.hi[:, 1::2])
        self.t[:half] = self.t[0::2]
        self.count = half
        self.width *= 2

    def bins(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, minima, maxima) of series ``j``'s bins, the partial one included (copies;
        while the width is one, minima and maxima are the samples themselves)."""
        c = self.count
        t, lo, hi = self.t[:c], self.lo[j, :c], self.hi[j, :c]
        if self._pn:
            return (np.append(t, self._pt), np.append(lo, self._plo[j]),
                    np.append(hi, self._phi[j]))  # fmt: skip
        return t.copy(), lo.copy(), hi.copy()

    def points(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of series ``j`` to draw: the samples themselves while the width
        is one, else each bin's minimum and maximum at its time."""
        t, lo, hi = self.bins(j)
        if self.width == 1:
            return t, lo
        return np.repeat(t, 2), np.column_stack([lo, hi]).ravel()
