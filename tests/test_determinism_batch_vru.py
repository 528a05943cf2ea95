"""Determinism in batches (`test_determinism_batch.py`) for the other two scenarios, in a file
of their own so that `--dist loadfile` runs them beside the first two."""

from __future__ import annotations

import pytest
from test_determinism import SCENARIOS, cache  # noqa: F401 (cache: the module's fixture)
from test_determinism_batch import HERE, check_batches

pytestmark = [pytest.mark.slow, pytest.mark.sumo, pytest.mark.zenoh]

THERE = tuple(n for n in SCENARIOS if n not in HERE)


def test_the_two_files_cover_every_scenario():
    assert sorted(HERE + THERE) == sorted(SCENARIOS) and len(THERE) == 2


@pytest.mark.parametrize("name", THERE)
def test_batch_logs_are_identical_on_1_job_2_jobs_dask_and_planner_processes(
    cache,  # noqa: F811 (the fixture imported above)
    tmp_path_factory,
    name,
):
    check_batches(cache, tmp_path_factory, name)
