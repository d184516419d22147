"""Fixed-bin histograms of durations, cheap enough to update every 1 kHz tick."""

import numpy as np

__all__ = ['Histogram']


class Histogram:
    """
    Fixed-bin histogram of durations (ns) for cheap running percentiles.

    ``add`` costs one index operation, so it may run every 1 kHz tick; percentiles are
    read from the cumulative counts at the diagnostics rate.
    """

    def __init__(self, bin_ns, n_bins):
        self.bin_ns = int(bin_ns)
        self.counts = np.zeros(int(n_bins), dtype=np.int64)
        self._last = int(n_bins) - 1
        self.n = 0
        self.max_ns = 0
        self.sum_ns = 0

    def add(self, value_ns):
        k = value_ns // self.bin_ns
        self.counts[k if k < self._last else self._last] += 1
        self.n += 1
        self.sum_ns += value_ns
        if value_ns > self.max_ns:
            self.max_ns = value_ns

    def _cumulative(self):
        """Cumulative counts up to the bin of the largest value (the bins above are empty)."""
        top = min(self.max_ns // self.bin_ns, self._last) + 1
        return np.cumsum(self.counts[:top])

    def percentile(self, p, cumulative=None):
        """Upper edge of the bin holding the p-th percentile, ns (0 when empty)."""
        if self.n == 0:
            return 0
        if cumulative is None:
            cumulative = self._cumulative()
        k = int(np.searchsorted(cumulative, p / 100.0 * self.n))
        return (k + 1) * self.bin_ns

    def summary(self, prefix, scale=1e-6, unit='ms'):
        """
        ``{prefix_p50_unit: ..., prefix_p99_unit, prefix_max_unit, prefix_mean_unit}``.

        The cumulative counts are summed once, over the occupied bins only: a diagnostics
        callback reads several histograms of 20 000-100 000 bins while the plant's tick
        waits for the interpreter (summing every bin twice took 6 ms for the plant's).
        """
        mean = self.sum_ns / self.n if self.n else 0.0
        cumulative = self._cumulative() if self.n else None
        return {f'{prefix}_p50_{unit}': self.percentile(50, cumulative) * scale,
                f'{prefix}_p99_{unit}': self.percentile(99, cumulative) * scale,
                f'{prefix}_max_{unit}': self.max_ns * scale,
                f'{prefix}_mean_{unit}': mean * scale}
