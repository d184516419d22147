"""
Dask: the same numbers in process and on a local cluster of 2 worker processes (issue 22).

A tiny problem of each kind that runs on the cluster (a study's seeds, a Monte Carlo, a
tuner's population), run both ways; every number must be bit-identical. The cluster binds
to 127.0.0.1 and is closed by its ``with`` block; the waits are bounded by pytest-timeout.
"""

import numpy as np
import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.evaluation.cluster import Cluster, chunks

pytest.importorskip('distributed')


def test_chunks_cover_the_range_in_order():
    for n, parts in ((10, 3), (2, 5), (7, 1), (0, 2)):
        got = [list(range(n))[sl] for sl in chunks(n, parts)]
        assert sum(got, []) == list(range(n))
        assert len(got) <= max(1, parts)


def test_bad_cluster_options_are_user_errors():
    with pytest.raises(UserError, match='not both'):
        Cluster(scheduler='tcp://127.0.0.1:1', workers=2)
    with pytest.raises(UserError, match='whole number'):
        Cluster(workers=-1)


@pytest.fixture(scope='module')
def local2():
    with Cluster(workers=2) as cluster:
        assert cluster.size == 2
        yield cluster


@pytest.mark.timeout(600)
def test_monte_carlo_is_bit_identical_on_two_workers(local2):
    from puma_fuzzy_ctc.evaluation.comparison import ComparisonConfig, run_comparison
    cfg = ComparisonConfig(modes=('flc',), scenarios=('step',), duration=0.2, monte_carlo=5)
    a = run_comparison(cfg).monte_carlo['step', 'flc']
    b = run_comparison(cfg, cluster=local2).monte_carlo['step', 'flc']
    assert a['diverged'] == b['diverged']
    for k in a:
        if k != 'diverged':
            for stat in ('mean', 'p95'):
                assert np.array_equal(a[k][stat], b[k][stat], equal_nan=True), k


@pytest.mark.timeout(600)
def test_tuner_population_is_bit_identical_on_two_workers(local2):
    from puma_fuzzy_ctc.tuning.cost import TuningCost
    from puma_fuzzy_ctc.tuning.search import tune
    kw = dict(population=9, generations=2, seed=3)
    a = tune('pd', cost=TuningCost('pd', scenarios=('ramp',), duration=0.2), **kw)
    b = tune('pd', cost=TuningCost('pd', scenarios=('ramp',), duration=0.2,
                                   cluster=local2), **kw)
    assert a.cost == b.cost and a.gains == b.gains
    assert np.array_equal(a.history, b.history)
    assert a.n_simulations == b.n_simulations


@pytest.mark.timeout(600)
def test_study_seeds_are_bit_identical_on_two_workers(local2):
    from puma_fuzzy_ctc.tuning.studies import StudySettings, table2_study
    s = StudySettings(seeds=(0, 1), population=9, generations=1, draws=1,
                      scenarios=('ramp',), tune_duration=0.2)
    a = table2_study(s, modes=('pd',))
    b = table2_study(s, modes=('pd',), cluster=local2)
    assert a == b
