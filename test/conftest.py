"""Shared pytest fixtures: isolated rclpy contexts and in-process executors (no launch_testing).

Every test process talks DDS on its own ROS_DOMAIN_ID, on loopback only (scripts/loopback.sh
sets the discovery range and, where allowed, a loopback-only network namespace). The run's base
domain is UAV_TEST_DOMAIN_ID, else derived from the PID; under pytest-xdist worker ``gwN`` uses
base + N, so the DDS graphs of parallel workers never see each other. Subprocesses inherit the
domain. Each test's nodes keep their mission state under its own tmp folder
(``UAV_FLEET_STATE_DIR``; tmp folders are per worker).

Markers, set here by folder (or explicitly in a test file): ``ros`` for tests on a DDS graph or
the built ROS workspace, ``sitl`` for ArduCopter SITL (all in one xdist group, run one after
another: fixed TCP ports, and each instance needs its CPU), ``slow`` for ROS-free tests that take
seconds of CPU. ``make test-fast`` runs the rest.
"""

from __future__ import annotations

import os
import resource
import time
from collections import defaultdict
from pathlib import Path
from typing import Callable, Iterator

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: test folders whose tests run on a DDS graph or need the built ROS workspace
ROS_FOLDERS = ("nodes", "fleet", "web", "recording", "sitl", "ros2cli")
#: test files outside those folders that need the built ROS workspace
ROS_FILES = ("test_env_hook.py", "test_packaging.py")
#: ROS-free tests that take seconds (kept out of ``make test-fast``): node id prefixes
SLOW = (
    "test/mavlink/test_backend.py",  # time-scaled flights against the emulator, in real time
    "test/mavlink/test_export.py::test_export_from_plan_json_without_ros",  # a fresh interpreter
    "test/test_demo_figures.py",
    "test/cli/test_cli_errors.py::test_ctrl_c_while_planning",
    "test/cli/test_campaign.py",
    "test/cli/test_cli.py::test_compare_writes_tables",
    "test/bench/test_scale.py",
    "test/core/search/test_solve.py::test_route_pool_recombination",
)


def worker_domain_id() -> int:
    """This process's ROS_DOMAIN_ID: the run's base (shared with the xdist workers through the
    environment) plus the worker's index, within 1..100."""
    base = os.environ.setdefault("UAV_TEST_DOMAIN_BASE", os.environ.get("UAV_TEST_DOMAIN_ID")
                                 or str(1 + os.getpid() % 100))
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    index = int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else 0
    return 1 + (int(base) - 1 + index) % 100


os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(worker_domain_id())
# Fast DDS's shared-memory transport reaches across network namespaces (/dev/shm is the host's):
# with it, another test run on this host that happens to use the same domain joins the graph.
# UDP only: scripts/loopback.sh's namespace then isolates the run, the domain ids its workers.
os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_collection_modifyitems(config, items) -> None:
    """Mark ``ros`` / ``sitl`` / ``slow`` by folder and fixture; SITL tests share one xdist group."""
    for item in items:
        rel = item.path.resolve().relative_to(ROOT / "test").parts
        if (len(rel) > 1 and rel[0] in ROS_FOLDERS) or rel[-1] in ROS_FILES or \
                {"ros_context", "ros_graph"} & set(item.fixturenames):
            item.add_marker(pytest.mark.ros)
        if rel[0] == "sitl" or item.get_closest_marker("sitl"):
            item.add_marker(pytest.mark.sitl)
            item.add_marker(pytest.mark.xdist_group("sitl"))
        if item.nodeid.startswith(SLOW):
            item.add_marker(pytest.mark.slow)


def pytest_addoption(parser) -> None:
    parser.addoption("--cpu-top", type=int, default=0, metavar="N",
                     help="after the run, print the N test files that used the most CPU seconds (user + sys of "
                          "the test process and of the child processes it waited for)")


def _cpu_seconds() -> float:
    """User + sys CPU seconds of this process (all its threads) and of its waited-for children."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def pytest_runtest_setup(item) -> None:
    item.stash[_CPU_START] = _cpu_seconds()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    """The test's CPU seconds (setup to teardown) ride on its teardown report (to the xdist controller)."""
    yield
    if item.config.getoption("cpu_top") and _CPU_START in item.stash:
        item.user_properties.append(("cpu_s", _cpu_seconds() - item.stash[_CPU_START]))


_CPU_START = pytest.StashKey[float]()
_CPU_BY_FILE: defaultdict[str, list[float]] = defaultdict(lambda: [0.0, 0])


def pytest_runtest_logreport(report) -> None:
    for name, value in report.user_properties if report.when == "teardown" else ():
        if name == "cpu_s":
            entry = _CPU_BY_FILE[report.nodeid.split("::")[0]]
            entry[0] += value
            entry[1] += 1


def pytest_terminal_summary(terminalreporter, config) -> None:
    top = config.getoption("cpu_top")
    if not top or not _CPU_BY_FILE:
        return
    total = sum(cpu for cpu, _ in _CPU_BY_FILE.values())
    terminalreporter.section(f"CPU seconds per test file (top {top} of {len(_CPU_BY_FILE)}; all tests {total:.1f} s)")
    for path, (cpu, count) in sorted(_CPU_BY_FILE.items(), key=lambda kv: -kv[1][0])[:top]:
        terminalreporter.write_line(f"{cpu:8.1f} s  {count:4d} tests  {path}")


class RosGraph:
    """Nodes of one test on one executor in an isolated context; spins until a condition holds."""

    def __init__(self, context) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.nodes: list = []

    def add(self, node):
        """Put ``node`` on the executor; it is destroyed with the graph."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node) -> None:
        """Take ``node`` off the executor and destroy it (e.g. to restart it)."""
        self.executor.remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def spin_until(self, condition: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``condition()`` is true (returns True) or ``timeout`` wall seconds pass (False)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return bool(condition())

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time (to let traffic that must NOT arrive show up)."""
        self.spin_until(lambda: False, timeout=seconds)

    def close(self) -> None:
        for node in reversed(self.nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self.nodes.clear()
        self.executor.shutdown(timeout_sec=1.0)


@pytest.fixture(autouse=True)
def state_dir(tmp_path, monkeypatch) -> Path:
    """Every test keeps its nodes' mission state in its own folder (subprocesses inherit it),
    so no node resumes the mission of an earlier test."""
    path = tmp_path / "state"
    monkeypatch.setenv("UAV_FLEET_STATE_DIR", str(path))
    return path


@pytest.fixture
def ros_context() -> Iterator[object]:
    """A fresh rclpy context on this process's domain, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def ros_graph(ros_context) -> Iterator[RosGraph]:
    """A :class:`RosGraph` in its own context; every node added is cleaned up."""
    graph = RosGraph(ros_context)
    try:
        yield graph
    finally:
        graph.close()
