"""
`puma_fuzzy_ctc.machine`: the one place that builds machine and software details.

Each detail is checked against a second source: the operating system's own calls, the
libraries' version attributes, git run by the test.
"""

import os
import subprocess
from pathlib import Path

import numba
import numpy
import scipy

from puma_fuzzy_ctc import machine

ROOT = Path(__file__).resolve().parents[2]


def test_machine_details_match_the_system():
    before = os.getloadavg()
    info = machine.machine_details()
    after = os.getloadavg()
    assert info['nproc'] == os.cpu_count()
    assert info['numba_threads'] == numba.get_num_threads()   # nothing here changes it
    assert info['numpy'] == numpy.__version__ and info['scipy'] == scipy.__version__
    assert info['numba'] == numba.__version__
    assert isinstance(info['cpu'], str) and info['cpu']
    # the kernel updates the load every 5 s: the reading lies between the two around it,
    # give or take the rounding to 0.01
    for got, lo, hi in zip(info['load_average'], before, after):
        assert min(lo, hi) - 0.005 <= got <= max(lo, hi) + 0.005
    if Path('/proc/meminfo').exists():
        total_kib = int(Path('/proc/meminfo').read_text().split()[1])   # MemTotal
        assert abs(info['memory_gib'] - total_kib / 2**20) <= 0.05      # rounded to 0.1


def test_cpu_model_is_the_cpuinfo_model_name():
    cpuinfo = Path('/proc/cpuinfo')
    names = [line.split(':', 1)[1].strip() for line in cpuinfo.read_text().splitlines()
             if line.startswith('model name')] if cpuinfo.exists() else []
    if names:
        assert machine.cpu_model() == names[0]
    else:
        assert machine.cpu_model()   # some text, never empty


def test_recorded_environment_variables(monkeypatch):
    monkeypatch.setenv('OPENBLAS_CORETYPE', 'Haswell')
    monkeypatch.delenv('OMP_NUM_THREADS', raising=False)
    info = machine.machine_details()
    assert info['OPENBLAS_CORETYPE'] == 'Haswell'
    assert 'OMP_NUM_THREADS' not in info


def test_source_commit_is_gits_head():
    git = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=ROOT, capture_output=True,
                         text=True)
    source = machine.source_commit()
    if git.returncode != 0:          # an installed copy without git
        assert source == {'commit': None, 'modified': None}
        return
    assert source['commit'] == git.stdout.strip()
    assert isinstance(source['modified'], list)
    assert all(p.startswith(('puma_fuzzy_ctc/', 'config/')) for p in source['modified'])


def test_the_loop_report_reads_the_details_it_is_given():
    """The Markdown header of bench loop takes cores, CPU, Python and the load from them."""
    from puma_fuzzy_ctc.benchmarks.loop_report import markdown
    info = machine.machine_details()
    info['load_average'] = [1.25, 1.0, 0.5]
    res = {'machine': info, 'settings': {'loadavg_1min_at_end': 2.5},
           'runs': {'realtime_default': {'fresh_share': 99.9}}, 'ratios': {},
           'targets': {}}
    first = markdown(res).splitlines()[0]
    assert first == (f"Machine: {os.cpu_count()} CPUs, {machine.cpu_model()}, Python "
                     f"{info['python']}, load average 1.25 at start, 2.5 at end.")
