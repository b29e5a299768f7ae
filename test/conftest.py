"""Shared pytest fixtures: isolated rclpy contexts and in-process executors (no launch_testing).

Every test process talks DDS on its own ROS_DOMAIN_ID (derived from its PID unless
UAV_TEST_DOMAIN_ID is set), on loopback only (scripts/loopback.sh sets the discovery range
and, where allowed, a loopback-only network namespace). Subprocesses inherit the domain.
Each test's nodes keep their mission state under its own tmp folder (``UAV_FLEET_STATE_DIR``).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = os.environ.get("UAV_TEST_DOMAIN_ID") or str(1 + os.getpid() % 100)
os.environ.setdefault("MPLBACKEND", "Agg")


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
