"""The nodes' running histograms (`puma_fuzzy_ctc.nodes.histogram.Histogram`)."""

import math
import random

import pytest

from puma_fuzzy_ctc.nodes.histogram import Histogram


def _edge_of_rank(values, p, bin_ns, last):
    """Upper edge of the bin of the smallest value with at least p % of values at or below."""
    ordered = sorted(values)
    rank = max(math.ceil(p / 100.0 * len(ordered)), 1)
    return (min(ordered[rank - 1] // bin_ns, last) + 1) * bin_ns


@pytest.mark.parametrize('seed', range(5))
def test_percentiles_are_the_bin_edges_of_the_sorted_values(seed):
    rng = random.Random(seed)
    h = Histogram(10_000, 20_000)
    values = [int(rng.expovariate(1 / 400_000)) for _ in range(rng.randrange(1, 3000))]
    for v in values:
        h.add(v)
    for p in (50, 90, 99):
        assert h.percentile(p) == _edge_of_rank(values, p, 10_000, 19_999), p
    s = h.summary('x')
    assert s['x_p50_ms'] == pytest.approx(h.percentile(50) * 1e-6)
    assert s['x_p99_ms'] == pytest.approx(h.percentile(99) * 1e-6)
    assert s['x_max_ms'] == pytest.approx(max(values) * 1e-6)
    assert s['x_mean_ms'] == pytest.approx(sum(values) / len(values) * 1e-6)


def test_values_past_the_last_bin_land_in_it_and_empty_reads_zero():
    h = Histogram(1_000, 10)
    assert h.percentile(50) == 0 and h.summary('e')['e_p99_ms'] == 0
    for v in (500, 1_500, 10**9, 10**9):
        h.add(v)
    assert h.percentile(50) == 2_000        # the second value's bin
    assert h.percentile(99) == 10_000       # the last bin's upper edge
    assert h.max_ns == 10**9
