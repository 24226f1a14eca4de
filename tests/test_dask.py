"""The Dask route: a local cluster's executor runs reproduce's jobs (optional extra `dask`)."""

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from exohand import tasks  # noqa: E402
from exohand.testbed.experiments import reproduce  # noqa: E402


def test_reproduce_on_a_local_dask_cluster_matches_the_process_pool():
    picked = [tasks.load("motor_tracking")]
    with distributed.Client(n_workers=2, threads_per_worker=1, processes=True,
                            dashboard_address=None) as client:
        dask_results, _ = reproduce(seeds=(1, 2), executor=client.get_executor(), tasks=picked,
                                    duration=1.5)
    local, _ = reproduce(seeds=(1, 2), tasks=picked, duration=1.5)
    for name, r in local.items():
        np.testing.assert_array_equal(dask_results[name]["seeds"], r["seeds"])
