"""The CPUs this process may use (its affinity), which the thread count and the default
kernel path follow."""
import os

import taichi as ti


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity, as cluster schedulers and containers
    set it), not the machine's count."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def kernel_threads() -> int:
    """The CPU threads the kernels of the initialised runtime run on: its
    ``cpu_max_num_threads``, capped by :func:`available_cpus` (a bare ``ti.init`` ignores the
    affinity)."""
    return min(ti.lang.impl.current_cfg().cpu_max_num_threads, available_cpus())
