"""The marker check of tests/conftest.py (COSIM_CHECK_MARKERS=1), on a throwaway test module run
by pytest in a child process: unmarked SUMO starts and Zenoh sessions fail, also through a
fixture that a marked test set up first; marked ones pass, and without the variable nothing
is checked."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sumo_nets import scenario_dir

pytestmark = [pytest.mark.slow, pytest.mark.sumo, pytest.mark.zenoh]

MODULE = """
import libsumo
import pytest
import zenoh

NET = {net!r}


def sumo():
    libsumo.start(["sumo", "-n", NET, "--end", "1", "--no-step-log", "true"])
    libsumo.close()


def session():
    conf = zenoh.Config()
    conf.insert_json5("scouting/multicast/enabled", "false")
    zenoh.open(conf).close()


@pytest.fixture(scope="module")
def shared():
    session()


@pytest.mark.sumo
def test_marked_sumo():
    sumo()


def test_unmarked_sumo():
    sumo()


@pytest.mark.zenoh
def test_marked_zenoh():
    session()


def test_unmarked_zenoh():
    session()


@pytest.mark.zenoh
def test_marked_sets_up_the_shared_fixture(shared):
    pass


def test_unmarked_uses_it_later(shared):
    pass


def test_neither():
    pass
"""


def run_inner(tmp_path: Path, check: bool) -> tuple[dict[str, str], str]:
    shutil.copy(Path(__file__).with_name("conftest.py"), tmp_path / "conftest.py")
    net = scenario_dir("wet-evasion") / "wet.net.xml"
    (tmp_path / "test_inner.py").write_text(MODULE.format(net=str(net)))
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    sumo: x\n    zenoh: x\n")
    env = {k: v for k, v in os.environ.items() if k != "COSIM_CHECK_MARKERS"}
    if check:
        env["COSIM_CHECK_MARKERS"] = "1"
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-rA", "-p", "no:cacheprovider", "test_inner.py"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    outcomes = dict(
        (name, outcome)
        for outcome, name in re.findall(
            r"^(PASSED|FAILED|ERROR) test_inner\.py::(\w+)", proc.stdout, re.M
        )
    )
    assert len(outcomes) == 7, proc.stdout + proc.stderr
    return outcomes, proc.stdout


def test_unmarked_starts_fail_with_the_check_on(tmp_path):
    outcomes, out = run_inner(tmp_path, check=True)
    assert outcomes == {
        "test_marked_sumo": "PASSED",
        "test_unmarked_sumo": "FAILED",
        "test_marked_zenoh": "PASSED",
        "test_unmarked_zenoh": "FAILED",
        "test_marked_sets_up_the_shared_fixture": "PASSED",
        "test_unmarked_uses_it_later": "ERROR",  # at setup: the fixture came from the cache
        "test_neither": "PASSED",
    }
    assert "calls libsumo.start but is not marked `sumo`" in out
    assert "calls zenoh.open in fixture 'shared' but is not marked `zenoh`" in out


def test_nothing_is_checked_without_the_variable(tmp_path):
    outcomes, _ = run_inner(tmp_path, check=False)
    assert set(outcomes.values()) == {"PASSED"}
