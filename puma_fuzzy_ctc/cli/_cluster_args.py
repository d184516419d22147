"""The ``--scheduler`` / ``--workers`` options of compare, study and tune (Dask)."""

__all__ = ['add_cluster_arguments', 'cluster_from_args']


def add_cluster_arguments(p, what):
    """Add ``--scheduler ADDRESS`` and ``--workers N`` to parser ``p``; ``what`` runs there."""
    p.add_argument('--scheduler', default='', metavar='ADDRESS',
                   help=f'run {what} on the workers of this Dask scheduler '
                        f'(tcp://host:8786; see README) instead of in process')
    p.add_argument('--workers', type=int, default=0, metavar='N',
                   help=f'run {what} on a local Dask cluster of N worker processes '
                        f'(127.0.0.1 only; default 0: in process). Same numbers either way')


def cluster_from_args(args):
    """Return the `evaluation.cluster.Cluster` the options name (not started)."""
    from puma_fuzzy_ctc.evaluation.cluster import Cluster
    return Cluster(scheduler=args.scheduler, workers=args.workers)
