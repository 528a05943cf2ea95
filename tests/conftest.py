"""Fixtures shared by the test modules, and the marker check.

With COSIM_CHECK_MARKERS=1 a test fails if it starts a SUMO simulation in the test process
(``libsumo.start`` / ``libsumo.load``, ``traci.start``) without the ``sumo`` marker, or opens a
Zenoh session (``zenoh.open``) without the ``zenoh`` marker -- also when a fixture it uses did,
module- and session-scoped ones included, whichever test set the fixture up. Child processes
(``cosim run``, batch zygotes, planner processes, netconvert) are not seen: mark those by hand.
"""

import functools
import importlib
import os
import signal

import pytest
from hypothesis import settings

# No per-example deadline: a wall-clock limit says nothing about correctness on a shared,
# loaded machine (hypothesis' default of 200 ms made property tests flaky under load).
settings.register_profile("cosim", deadline=None)
settings.load_profile("cosim")


@pytest.fixture(scope="module")
def planner_startup_guard():
    """Planner processes may take long to come up on a loaded machine (a lane-follow planner
    took over 60 s at load 10): the start-up timeout of a module's planner processes is then a
    hang guard only (900 s; `COSIM_PLANNER_STARTUP_TIMEOUT`, shipped 60 s), set before any
    zygote starts. Modules ask for it with `pytest.mark.usefixtures("planner_startup_guard")`."""
    from cosim.remote_planners import STARTUP_TIMEOUT_ENV

    mp = pytest.MonkeyPatch()
    mp.setenv(STARTUP_TIMEOUT_ENV, "900")
    yield
    mp.undo()


@pytest.fixture
def folder(tmp_path):
    """A scenario folder holding a stand-in net file, for scenario.toml loader tests."""
    (tmp_path / "x.net.xml").write_text("<net/>")
    return tmp_path


def pytest_configure(config):
    # The Ctrl-C tests send SIGINT to `cosim` processes as a terminal would to a foreground job.
    # A test run started in the background of a non-interactive shell (`cmd &`) inherits SIGINT
    # ignored, and so would every process it starts (an ignored signal stays ignored across
    # exec, and Python then installs no KeyboardInterrupt handler): handled here, it is reset to
    # the default in the processes the tests start.
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if os.environ.get("COSIM_CHECK_MARKERS") == "1":
        config.pluginmanager.register(MarkerCheck(), MarkerCheck.NAME)


def pytest_unconfigure(config):
    check = config.pluginmanager.get_plugin(MarkerCheck.NAME)
    if check is not None:
        check.uninstall()
        config.pluginmanager.unregister(check)


class MarkerCheck:
    """Wraps the calls that start SUMO or open Zenoh, and fails the unmarked tests behind them."""

    NAME = "cosim-marker-check"
    WATCHED = {
        "sumo": (("libsumo", "start"), ("libsumo", "load"), ("traci", "start")),
        "zenoh": (("zenoh", "open"),),
    }

    def __init__(self) -> None:
        self.pid = os.getpid()
        self.item = None  # the test whose setup, call or teardown is running
        self.fixtures = []  # the fixtures being set up just now, innermost last
        self.by_test = {}  # nodeid -> {marker: what it called}
        self.by_fixture = {}  # FixtureDef -> {marker: what it called}
        self.outside = []  # calls outside any test (collection, a stray thread)
        self.failed = set()  # nodeids already failed by the check (once per test)
        self.undo = []
        for marker, targets in self.WATCHED.items():
            for module_name, attr in targets:
                module = importlib.import_module(module_name)
                original = getattr(module, attr)
                setattr(module, attr, self._watch(original, marker, f"{module_name}.{attr}"))
                self.undo.append((module, attr, original))

    def uninstall(self) -> None:
        for module, attr, original in reversed(self.undo):
            setattr(module, attr, original)
        self.undo.clear()

    def _watch(self, original, marker: str, what: str):
        @functools.wraps(original)
        def watched(*args, **kwargs):
            self._note(marker, what)
            return original(*args, **kwargs)

        return watched

    def _note(self, marker: str, what: str) -> None:
        if os.getpid() != self.pid:  # a forked child
            return
        if self.item is None:
            self.outside.append(what)
            return
        self.by_test.setdefault(self.item.nodeid, {}).setdefault(marker, what)
        for fixturedef in self.fixtures:
            self.by_fixture.setdefault(fixturedef, {}).setdefault(marker, what)

    def _unmarked(self, item) -> dict[str, str]:
        """marker -> what the test called (itself, or a fixture it uses) without the marker."""
        calls = dict(self.by_test.get(item.nodeid, {}))
        info = getattr(item, "_fixtureinfo", None)
        for defs in info.name2fixturedefs.values() if info is not None else ():
            if defs:
                for marker, what in self.by_fixture.get(defs[-1], {}).items():
                    calls.setdefault(marker, f"{what} in fixture '{defs[-1].argname}'")
        return {m: w for m, w in sorted(calls.items()) if item.get_closest_marker(m) is None}

    def _phase(self, item):
        self.item = item
        try:
            result = yield
        finally:
            self.item = None
        unmarked = {} if item.nodeid in self.failed else self._unmarked(item)
        if unmarked:
            self.failed.add(item.nodeid)
            pytest.fail(
                "COSIM_CHECK_MARKERS: "
                + "; ".join(f"calls {what} but is not marked `{m}`" for m, what in unmarked.items())
                + " -- add "
                + ", ".join(f"@pytest.mark.{m}" for m in unmarked)
                + " (or the module's pytestmark)",
                pytrace=False,
            )
        return result

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_setup(self, item):
        return (yield from self._phase(item))

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_call(self, item):
        return (yield from self._phase(item))

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_teardown(self, item):
        return (yield from self._phase(item))

    @pytest.hookimpl(wrapper=True)
    def pytest_fixture_setup(self, fixturedef, request):
        self.fixtures.append(fixturedef)
        try:
            return (yield)
        finally:
            self.fixtures.pop()

    def pytest_sessionfinish(self, session):
        if self.outside:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter):
        if self.outside:
            terminalreporter.write_line(
                "COSIM_CHECK_MARKERS: called outside any test (at collection, or from a thread "
                "that outlived its test): " + ", ".join(sorted(set(self.outside))),
                red=True,
            )
