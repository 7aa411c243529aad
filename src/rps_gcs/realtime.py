"""Process-level settings for the real-time processes (call before numpy is imported).

OpenBLAS's worker threads busy-wait between calls; the control loop's many tiny matrix
products kept one spinning all the time: rps-gcs used 111 % of a core with the default and
17 % with one BLAS thread (bench/gcs_latency.py, docs/performance.md).
"""

import os


def single_threaded_blas() -> None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
