"""
Where a study's independent tasks run: in process, on a local Dask cluster, or on a cluster.

`Cluster` maps a function over independent tasks (the seeds of a study, chunks of Monte Carlo
draws, chunks of the tuner's population) and returns the results in task order:

* ``Cluster()``: in process, one task after another (the default; no Dask needed);
* ``Cluster(workers=N)``: a `distributed.LocalCluster` of N worker processes, one thread
  each, on 127.0.0.1 only, started and stopped with the ``with`` block;
* ``Cluster(scheduler='tcp://host:8786')``: the workers of a ``dask scheduler`` the user
  started (``dask worker tcp://host:8786`` on each machine, each with this package
  installed at the same commit).

Each task is deterministic (seeded, and every closed-loop run of a batch is computed on its
own), so the three give bit-identical numbers; only the wall time differs.
"""

from puma_fuzzy_ctc.errors import UserError

__all__ = ['Cluster', 'chunks']


def chunks(n, parts):
    """Split ``range(n)`` into at most ``parts`` contiguous slices of near-equal size."""
    parts = max(1, min(int(parts), n)) if n else 1
    bounds = [round(k * n / parts) for k in range(parts + 1)]
    return [slice(lo, hi) for lo, hi in zip(bounds, bounds[1:]) if hi > lo]


class Cluster:
    """
    A map over independent tasks, in process or on Dask workers.

    Parameters
    ----------
    scheduler : str
        Address of a running Dask scheduler (``tcp://host:port``); empty: none.
    workers : int
        Worker processes of a local cluster (0: in process). Not with ``scheduler``.

    """

    def __init__(self, scheduler='', workers=0):
        if scheduler and workers:
            raise UserError('give --scheduler ADDRESS or --workers N, not both')
        if isinstance(workers, bool) or int(workers) != workers or workers < 0:
            raise UserError(f'--workers must be a whole number >= 0; got {workers!r}')
        self.scheduler = str(scheduler or '')
        self.workers = int(workers)
        self._client = None
        self._local = None

    @property
    def parallel(self):
        """Return True when tasks go to Dask workers."""
        return bool(self.scheduler or self.workers)

    def __enter__(self):
        if not self.parallel:
            return self
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise UserError('--scheduler and --workers need dask and distributed: '
                            'pip install -r requirements-core.txt') from None
        if self.workers:
            self._local = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                       processes=True, host='127.0.0.1',
                                       dashboard_address=None)
            self._client = Client(self._local)
        else:
            try:
                self._client = Client(self.scheduler, timeout=30)
            except (OSError, TimeoutError, ValueError) as exc:
                raise UserError(f'cannot reach the Dask scheduler {self.scheduler!r} '
                                f'({exc}); start one with `dask scheduler` and give its '
                                f'address') from None
        return self

    def __exit__(self, *exc):
        if self._client is not None:
            self._client.close()
        if self._local is not None:
            self._local.close()
        self._client = self._local = None
        return False

    @property
    def size(self):
        """How many tasks can run at once (1 in process)."""
        if self._client is None:
            return 1
        return max(1, sum(self._client.nthreads().values()))

    def map(self, fn, tasks):
        """Return ``[fn(t) for t in tasks]``, computed in process or on the workers."""
        tasks = list(tasks)
        if self._client is None:
            return [fn(t) for t in tasks]
        futures = self._client.map(fn, tasks, pure=False)
        return self._client.gather(futures)

    def to_dict(self):
        """Where the tasks ran (written into every output)."""
        if self.scheduler:
            return {'where': 'dask scheduler', 'scheduler': self.scheduler}
        if self.workers:
            return {'where': 'local dask cluster', 'workers': self.workers,
                    'threads_per_worker': 1}
        return {'where': 'in process'}
