"""``fleet``: start the fleet of :mod:`.description` as processes, where ``ros2 launch`` is not available.

``ros2 run uav_fleet_planner fleet --count 2 --fail uav_2:1200 --record out/bag`` starts the
same nodes, with the same parameters, as ``ros2 launch uav_fleet_planner fleet_sim.launch.py
count:=2 fail:=uav_2:1200 record:=out/bag``; ``--sitl`` the SITL fleet of ``fleet_sitl.launch.py``.
It runs until Ctrl-C (or, with ``--exit-when-finished``, until ``/fleet/progress`` says the
mission is finished), then stops every node with SIGINT. It supervises the fleet as ``ros2
launch`` does with ``respawn``: a supervised node that exits is started again ``--respawn-delay``
s later (and resumes its mission state), unless it exited with 2, a configuration error that a
restart would repeat. Any other node that exits with an error stops the fleet with its exit
code; a bad argument exits 2 with a one-line error.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..core.scenario import ScenarioError
from ..mission_store import StoreError
from ..nodes.entry import SIGNALS, guarded
from .description import ARGUMENTS, FleetArgs, FleetError, NodeEntry, fleet_nodes, fleet_scenario, \
    fleet_scenario_file, fresh_start

PACKAGE = "uav_fleet_planner"
STOP_WAIT_S = 10.0
#: Exit code of a node's configuration error: not respawned, a restart would repeat it.
CONFIG_ERROR = 2


def package_path(*parts: str) -> Path:
    """A path under this package's install prefix (ament index), else beside the running script."""
    try:
        from ament_index_python.packages import get_package_prefix

        return Path(get_package_prefix(PACKAGE), *parts)
    except (ImportError, LookupError):
        return Path(sys.argv[0]).resolve().parents[2].joinpath(*parts)


def ros_value(value: bool | int | float | str) -> str:
    """A parameter value as ``-p name:=VALUE`` reads it (YAML): strings quoted, floats with a point."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))


def command(entry: NodeEntry, bin_dir: Path) -> list[str]:
    """The command line that runs ``entry``: its executable with remappings and ``-p`` parameters."""
    cmd = [str(bin_dir / entry.executable), "--ros-args", "-r", f"__node:={entry.name}"]
    if entry.namespace:
        cmd += ["-r", f"__ns:=/{entry.namespace}"]
    for old, new in entry.remappings:
        cmd += ["-r", f"{old}:={new}"]
    for name, value in entry.parameters.items():
        cmd += ["-p", f"{name}:={ros_value(value)}"]
    return cmd


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fleet", description=__doc__.splitlines()[0])
    for name, default, help_text in ARGUMENTS:
        flag = "--" + name.replace("_", "-")
        if default == "false":  # a switch here, name:=true in a launch file
            p.add_argument(flag, action="store_const", const="true", default=default, help=help_text)
        elif default == "true":  # on by default: --no-NAME turns it off
            p.add_argument("--no-" + name.replace("_", "-"), dest=name, action="store_const", const="false",
                           default=default, help=f"{name} off; {help_text}")
        else:
            p.add_argument(flag, default=default, help=f"{help_text} (default: {default!r})")
    p.add_argument("--sitl", action="store_true", help="the SITL fleet (mavlink backend, wall clock)")
    p.add_argument("--sitl-config", default="", help="SITL params file (default: the installed config/fleet_sitl.yaml)")
    p.add_argument("--exit-when-finished", action="store_true", help="stop the fleet once the mission is finished")
    p.add_argument("--dry-run", action="store_true", help="print the commands and exit")
    return p


def describe(ns: argparse.Namespace) -> list[NodeEntry]:
    """The fleet's nodes from the parsed arguments (raises FleetError / ScenarioError)."""
    values = {name: getattr(ns, name) for name, _, _ in ARGUMENTS}
    fixed = {}
    if ns.sitl:
        fixed = {"backend": "mavlink",
                 "sitl_config": ns.sitl_config or str(package_path("share", PACKAGE, "config", "fleet_sitl.yaml"))}
    args = FleetArgs.from_strings(values, **fixed)
    scenario = fleet_scenario(args)
    folder = Path(tempfile.mkdtemp(prefix="uav_fleet_")) if args.uav_ids or args.count else Path()
    return fleet_nodes(args, scenario, fleet_scenario_file(args, scenario, folder))


class Fleet:
    """The running processes of a fleet, the supervised ones restarted when they exit."""

    def __init__(self, entries: list[NodeEntry], bin_dir: Path) -> None:
        self.bin_dir = bin_dir
        self.procs: list[tuple[NodeEntry, subprocess.Popen]] = []
        self._respawn_at: dict[int, float] = {}  # index in procs -> monotonic time of its restart
        try:
            for e in entries:
                self._start(e)
        except BaseException:  # e.g. Ctrl-C while starting: stop the nodes already started
            self.stop()
            raise

    def _start(self, entry: NodeEntry, index: int | None = None) -> subprocess.Popen:
        """Start ``entry`` and put it on the list (appended, or at ``index``): SIGINT/SIGTERM wait
        until the child is on it, so a Ctrl-C meanwhile still stops it (the nodes start with both
        blocked anyway, see setup.py, and unblock them in their entry point)."""
        unblocked = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        try:
            p = subprocess.Popen(command(entry, self.bin_dir))
            if index is None:
                self.procs.append((entry, p))
            else:
                self.procs[index] = (entry, p)
            return p
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, unblocked)

    def supervise(self) -> tuple[NodeEntry, int] | None:
        """Restart the supervised nodes that exited (after their respawn delay); returns a node
        that exited with an error and is not restarted, and its code."""
        now = time.monotonic()
        for i, (e, p) in enumerate(self.procs):
            code = p.poll()
            if code is None:
                continue
            if not e.respawn or code == CONFIG_ERROR:
                if code != 0:
                    return e, code
                continue
            if i not in self._respawn_at:
                self._respawn_at[i] = now + e.respawn_delay_s
                print(f"fleet: {e.full_name()} exited with {code}; restarting it in {e.respawn_delay_s:g} s",
                      file=sys.stderr, flush=True)
            elif now >= self._respawn_at[i]:
                del self._respawn_at[i]
                self._start(e, i)
                print(f"fleet: {e.full_name()} restarted (pid {self.procs[i][1].pid})", file=sys.stderr, flush=True)
        return None

    def stop(self) -> None:
        """SIGINT to every node but the first started (the recorder, when there is one), then to
        that one; SIGKILL to any still running STOP_WAIT_S after its SIGINT."""
        procs = [p for _, p in self.procs]
        for group in (procs[1:], procs[:1]):
            for p in group:
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            deadline = time.monotonic() + STOP_WAIT_S
            for p in group:
                try:
                    p.wait(timeout=max(deadline - time.monotonic(), 0.1))
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


class ProgressWatch:
    """Follows ``/fleet/progress`` in this process; :attr:`latest` is the last message."""

    def __init__(self, namespace: str) -> None:
        import rclpy
        from rclpy.node import Node

        from uav_fleet_msgs.msg import MissionProgress

        from ..nodes import interfaces as itf

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node("fleet_monitor", namespace="/" + namespace, context=self.context)
        self.latest = None
        self.node.create_subscription(MissionProgress, itf.FLEET_PROGRESS, self._on_progress, itf.LATCHED)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_progress(self, msg) -> None:
        self.latest = msg

    def spin(self, timeout_s: float) -> bool:
        """Spin for up to ``timeout_s``; True once the mission is finished."""
        self.executor.spin_once(timeout_sec=timeout_s)
        return bool(self.latest is not None and self.latest.finished)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    ns = parser().parse_args(argv)
    try:
        entries = describe(ns)
        if not ns.dry_run:
            entries = fresh_start(entries)
    except (FleetError, ScenarioError, StoreError) as e:
        print(f"fleet: error: {e}", file=sys.stderr)
        return 2
    bin_dir = package_path("lib", PACKAGE)
    if ns.dry_run:
        for e in entries:
            print(" ".join(command(e, bin_dir)))
        return 0
    watch = ProgressWatch(ns.namespace.strip("/")) if ns.exit_when_finished else None
    fleet = Fleet(entries, bin_dir)
    code = 0
    try:
        for e in entries:
            if e.executable == "web_view":
                port = e.parameters["port"]
                print(f"fleet: operator page at http://127.0.0.1:{port}/" if port else
                      "fleet: operator page on a free port: see web_view's 'operator page at' line", flush=True)
        while True:
            if watch is not None and watch.spin(0.2):
                p = watch.latest
                print(f"fleet: mission finished: {p.collected} collected, {p.abandoned} abandoned of {p.total}; "
                      f"dropped UAVs: {', '.join(p.dropped_uavs) or 'none'}", flush=True)
                break
            if watch is None:
                time.sleep(0.2)
            failed = fleet.supervise()
            if failed:
                print(f"fleet: {failed[0].executable} ({failed[0].namespace or '/'}) exited with {failed[1]}; "
                      "stopping the fleet", file=sys.stderr, flush=True)
                code = failed[1]
                break
    except KeyboardInterrupt:
        pass
    finally:
        fleet.stop()
        if watch is not None:
            watch.close()
    return code


def run() -> int:
    """The ``fleet`` executable: :func:`main`, with Ctrl-C and SIGTERM raising KeyboardInterrupt from the
    start, also when started in the background (which ignores SIGINT), and exit code 0 on them."""
    return guarded(main)


if __name__ == "__main__":
    sys.exit(run())
