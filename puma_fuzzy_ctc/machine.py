"""
The machine and the software a result was produced with, for every output that records them.

A speed figure means little without the CPU, the core count and the load it was measured
under, and a tuned gain or a comparison is reproducible only with the versions and the
source commit that produced it. The benchmarks, the tuning study and the comparison all
take these details from here, so that every output names them the same way.

Nothing is imported at module load beyond the standard library (numpy, scipy and numba are
imported when asked for their versions), and nothing here imports rclpy or a layer: every
layer may use it, like `puma_fuzzy_ctc.errors`.
"""

import os
import platform
import subprocess
from pathlib import Path

__all__ = ['machine_details', 'software_versions', 'source_commit', 'load_average',
           'cpu_model']

#: Environment variables that change the figures and are therefore recorded when set.
RECORDED_ENVIRONMENT = ('OPENBLAS_CORETYPE', 'NUMBA_NUM_THREADS', 'OMP_NUM_THREADS')


def cpu_model():
    """Return the CPU's model name (``/proc/cpuinfo``), else `platform.processor`."""
    try:
        with open('/proc/cpuinfo') as fh:
            for line in fh:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def load_average():
    """Return the 1, 5 and 15 minute load averages (rounded to 0.01), or None."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def _memory_gib():
    try:
        with open('/proc/meminfo') as fh:
            return round(int(fh.readline().split()[1]) / 2**20, 1)  # MemTotal, kB
    except (OSError, ValueError, IndexError):
        return None


def software_versions():
    """Return the versions of Python, the numerical libraries and the operating system."""
    import numba
    import numpy
    import scipy
    return {'python': platform.python_version(), 'numpy': numpy.__version__,
            'scipy': scipy.__version__, 'numba': numba.__version__,
            'platform': platform.platform(), 'machine': platform.machine()}


def machine_details():
    """
    Return the machine's details: CPU, cores, memory, load, versions, relevant variables.

    Returns
    -------
    dict
        ``nproc`` (logical CPUs), ``cpu`` (model name), ``memory_gib``, ``load_average``
        (1, 5, 15 min, at the call), ``numba_threads`` (the threads numba's parallel
        kernels may use: ``NUMBA_NUM_THREADS``, by default the cores), the
        `software_versions`, and each variable of `RECORDED_ENVIRONMENT` that is set. A
        detail the system does not give is None.

    """
    import numba
    # the configured count, not numba.get_num_threads(): that call starts numba's threading
    # layer, which a benchmark's process should not get from writing down its details
    info = {'nproc': os.cpu_count(), 'cpu': cpu_model(), 'memory_gib': _memory_gib(),
            'load_average': load_average(), 'numba_threads': numba.config.NUMBA_NUM_THREADS,
            **software_versions()}
    info.update({var: os.environ[var] for var in RECORDED_ENVIRONMENT if var in os.environ})
    return info


def source_commit():
    """
    Return the git commit of the package's sources and the files that differ from it.

    Returns
    -------
    dict
        ``commit`` (None outside a git checkout, e.g. an installed package) and
        ``modified``: the paths under ``puma_fuzzy_ctc/`` and ``config/`` with uncommitted
        changes (None when git could not be asked).

    """
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=root, capture_output=True,
                              text=True, timeout=10)
        dirty = subprocess.run(['git', 'status', '--porcelain', '--', 'puma_fuzzy_ctc',
                                'config'], cwd=root, capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {'commit': None, 'modified': None}
    if head.returncode != 0:
        return {'commit': None, 'modified': None}
    return {'commit': head.stdout.strip() or None,
            'modified': sorted(line[3:] for line in dirty.stdout.splitlines() if line.strip())}
