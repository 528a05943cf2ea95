"""Determinism, exactly, in batches (see `test_determinism.py`): the same variants give
bit-identical logs and the same batch table (every column but the wall-clock ones) on 1 job, on
2 jobs, on a Dask LocalCluster (loopback) and on 2 jobs with planner processes, for each of the
four scenarios at its golden duration."""

from __future__ import annotations

import pandas as pd
import pytest
from test_determinism import (  # noqa: F401 (cache: the module's fixture)
    SCENARIOS,
    VARIANTS,
    _wall_clock,
    batch,
    cache,
    same,
)

pytestmark = [pytest.mark.slow, pytest.mark.sumo, pytest.mark.zenoh]


@pytest.mark.parametrize("name", SCENARIOS)
def test_batch_logs_are_identical_on_1_job_2_jobs_dask_and_planner_processes(
    cache,  # noqa: F811 (the fixture imported above)
    tmp_path_factory,
    name,
):
    one, table = batch(cache, tmp_path_factory, name, "1 job")
    for kind in ("2 jobs", "dask", "2 jobs, planner processes"):
        other, t2 = batch(cache, tmp_path_factory, name, kind)
        for v in range(VARIANTS):
            same(one[v], other[v])
        cols = [c for c in table.columns if c in t2.columns and not _wall_clock(c)]
        pd.testing.assert_frame_equal(table[cols], t2[cols], check_exact=True)
