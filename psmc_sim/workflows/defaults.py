"""Defaults that the workflows use and the command line's help shows, in a module that imports nothing.

The command line builds its parser before it knows the command: reading these from the
workflow modules would import the simulator (numba, MuJoCo) for ``psmc-sim --help``.
"""

from __future__ import annotations

__all__ = ["DEFAULT_CHUNK", "DEFAULT_CHUNK_RUNS", "PLOT_METRICS"]

#: Runs per chunk of a batch by default (``psmc-sim batch --chunk``). Batching more runs than
#: this barely lowers the cost per run (measured: 0.055 s per 7 s run for 3 together, 0.035 for
#: 12, 0.033 for 48, on 2 cores), while an interrupt loses at most one chunk.
DEFAULT_CHUNK_RUNS = 8
#: Runs a sweep simulates together per chunk (``psmc-sim sweep --chunk``). A sweep of 1000 runs
#: of 10 s in chunks of 64 peaks at 0.6-0.8 GB resident (measured by ``psmc-sim bench --parts
#: memory``); each run in a chunk adds about 3 MB.
DEFAULT_CHUNK = 64
#: Metrics a sweep draws against its first axis, one figure each.
PLOT_METRICS = ("overshoot_deg", "settling_s", "rms_err_deg", "sat_s", "peak_speed_dps", "resume_tau_s")
