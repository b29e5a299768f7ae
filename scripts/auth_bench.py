"""Print the cost of the authentication tag per message: µs per sign and per verify.

For each signed message type (its CDR size in bytes; a UavStatus with 64 sensors collected, a SensorData, a
SensorHello, a SensorNetworkUpdate and a Replan request holding four statuses) it signs
``--count`` messages and verifies them with a fresh key, serialization included (as the nodes
do it: :mod:`uav_fleet_planner.nodes.auth`), and prints the median of ``--repeat`` runs. No
graph is started. Run: ``scripts/loopback.sh python scripts/auth_bench.py``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import rclpy
from rclpy.serialization import serialize_message
from rclpy.node import Node
from rclpy.parameter import Parameter

from uav_fleet_msgs.msg import SensorData, SensorHello, SensorNetworkUpdate, UavStatus
from uav_fleet_msgs.srv import Replan
from uav_fleet_planner.core.auth import generate_key_file
from uav_fleet_planner.nodes.auth import PARAMETERS, MessageAuth
from uav_fleet_planner.nodes.parameters import declare


def samples() -> dict[str, object]:
    status = UavStatus(uav_id="uav_1", plan_id=3, state=UavStatus.EN_ROUTE, battery_s=812.5,
                       sensors_collected=list(range(64)), detail="flying")
    return {
        "UavStatus": status,
        "SensorData": SensorData(uav_id="uav_1", sensor_id=17, ok=True, data_bytes=500000, upload_s=12.0),
        "SensorHello": SensorHello(uav_id="uav_1", sensor_id=17, cp_id=4),
        "SensorNetworkUpdate": SensorNetworkUpdate(event=SensorNetworkUpdate.DIED),
        "Replan.Request": Replan.Request(dropped_uav_ids=["uav_2"], uav_states=[status] * 4,
                                         collected_sensor_ids=list(range(40)), reason="uav_2: reported FAILED"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=2000, help="messages per run (default 2000)")
    ap.add_argument("--repeat", type=int, default=5, help="runs, the median is printed (default 5)")
    args = ap.parse_args()
    rclpy.init()
    with tempfile.TemporaryDirectory() as tmp:
        key_file = os.path.join(tmp, "fleet.key")
        generate_key_file(key_file, "bench")
        node = Node("auth_bench", parameter_overrides=[Parameter("key_file", value=key_file)])
        declare(node, PARAMETERS)
        sender, receiver = MessageAuth(node), MessageAuth(node)
        print(f"{'message':<20} {'bytes':>6} {'sign µs':>8} {'verify µs':>9}")
        for name, msg in samples().items():
            sign_us, verify_us = [], []
            for _ in range(args.repeat):
                t = time.perf_counter()
                for _ in range(args.count):
                    sender.sign(msg)
                sign_us.append((time.perf_counter() - t) / args.count * 1e6)
                receiver.verifier._last.clear()  # the same message each time: no replay check here
                t = time.perf_counter()
                for _ in range(args.count):
                    assert receiver.refused(name, msg) is None
                    receiver.verifier._last.clear()
                verify_us.append((time.perf_counter() - t) / args.count * 1e6)
            size = len(serialize_message(msg))
            print(f"{name:<20} {size:>6} {statistics.median(sign_us):>8.1f} {statistics.median(verify_us):>9.1f}")
        node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
