"""Machine details and timing helpers shared by the benchmarks."""

import os
import platform
import statistics
import time

__all__ = ['machine_info', 'median_time', 'format_machine']


def _cpu_model():
    try:
        with open('/proc/cpuinfo') as fh:
            for line in fh:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def machine_info():
    """CPU, core count, memory and software versions of this machine."""
    import numba
    import numpy as np
    info = {'cpu': _cpu_model(), 'cores': os.cpu_count(), 'python': platform.python_version(),
            'numpy': np.__version__, 'numba': numba.__version__,
            'platform': platform.platform()}
    try:
        with open('/proc/meminfo') as fh:
            info['memory_gib'] = round(int(fh.readline().split()[1]) / 2**20, 1)
    except (OSError, ValueError, IndexError):
        pass
    for var in ('OPENBLAS_CORETYPE', 'NUMBA_NUM_THREADS'):
        if var in os.environ:
            info[var] = os.environ[var]
    try:
        info['load_avg_1min'] = round(os.getloadavg()[0], 2)
    except OSError:
        pass
    return info


def format_machine(info):
    return ', '.join(f'{k}={v}' for k, v in info.items())


def median_time(func, repeat=7, number=1, warmup=1):
    """Median wall time of ``func()`` per call over ``repeat`` rounds of ``number`` calls."""
    for _ in range(warmup):
        func()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            func()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples), samples
