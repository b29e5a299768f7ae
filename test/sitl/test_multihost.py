"""Ground station and companion computers as network namespaces, with real SITL beside each proxy.

``multihost.py`` builds the hosts (a private /24 over veth links, inside namespaces this test
makes, never the machine's interfaces), flies config/fleet_sitl.yaml over lossy links (10 % each
way) and cuts uav_1's link for 3 s (shorter than the coordinator's 8 s status timeout) and
uav_2's for 14 s (longer). Needs root, ``ip``, ``unshare`` and ``iptables``; skips saying why.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.sitl
HARNESS = Path(__file__).parent / "multihost.py"
FLYING = (2, 3)  # EN_ROUTE, COLLECTING
COLLECTED = 2  # SensorState.COLLECTED


def test_partitioned_uavs_keep_flying_and_their_data_reaches_the_ledger(arducopter, tmp_path):
    """Short partition: not dropped, flies on. Long partition: dropped and re-planned, then back;
    what it read meanwhile reaches the ledger. Nothing lost, nothing counted twice."""
    missing = [t for t in ("ip", "unshare", "iptables") if shutil.which(t) is None]
    if os.geteuid() != 0 or missing:
        why = f"multi-host test needs root and {', '.join(missing) or 'ip, unshare, iptables'}"
        print(f"SKIP: {why}")
        pytest.skip(why)
    out = tmp_path / "report.json"
    cmd = ["unshare", "-n", "-m", "--propagation", "private", sys.executable, str(HARNESS),
           "--arducopter", str(arducopter), "--workdir", str(tmp_path), "--out", str(out)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=420)
    assert run.returncode == 0 and out.is_file(), run.stderr[-3000:]
    r = json.loads(out.read_text())
    assert r["both_flying"], r["events"][-10:]
    assert r["finished"], (r["progress"], r["events"][-10:])
    assert all(a.startswith("10.77.0.") for a in r["addresses"].values())
    assert all(n > 0 for n in r["dropped_packets"].values()), r["dropped_packets"]
    p = r["progress"]
    assert p["pending"] == 0 and p["assigned"] == 0 and p["collected"] + p["abandoned"] == p["total"]
    rows = {sid: (state, uav, reason) for sid, state, uav, reason in p["rows"]}
    assert len(rows) == p["total"]  # one row per sensor: none counted twice
    assert all(state == COLLECTED or reason for state, _, reason in rows.values())

    def statuses(uav, after=None, before=None):
        return [e for e in r["events"] if e["kind"] == "status" and e["uav"] == uav
                and (after is None or e["wall"] > after) and (before is None or e["wall"] < before)]

    # uav_1, 3 s cut: not dropped; the vehicle flew on meanwhile (its first status after the heal
    # is further along than its last one before the cut)
    cut, healed = r["partitions"]["uav_1"]
    short = healed - cut
    assert "uav_1" not in p["dropped"]
    before, after = statuses("uav_1", before=cut)[-1], statuses("uav_1", after=healed)[0]
    assert (after["wp"], len(after["collected"])) != (before["wp"], len(before["collected"])) or \
        abs(after["x"] - before["x"]) + abs(after["y"] - before["y"]) > 2.0, (before, after)
    assert statuses("uav_1")[-1]["state"] == 5  # LANDED
    # uav_2, 14 s cut: dropped (status silence > 8 s), re-planned, heard again after the heal
    cut, healed = r["partitions"]["uav_2"]
    assert "uav_2" in p["dropped"] and p["plan"] >= 1
    back = statuses("uav_2", after=healed)
    assert back, "uav_2 never heard from after the heal"
    read_by_2 = set(back[-1]["collected"])
    read_in_partition = read_by_2 - set(statuses("uav_2", before=cut)[-1]["collected"])
    for sid in read_by_2:  # every sensor it read reached the ledger as collected
        assert rows[sid][0] == COLLECTED, (sid, rows[sid])
    print(f"\nmulti-host: links dropped {r['dropped_packets']} packets; uav_1 cut {short:.1f} s "
          f"and kept flying; uav_2 cut {healed - cut:.1f} s, dropped, back, {len(read_in_partition)} sensors read while cut reached the "
          f"ledger; {p['collected']} collected, {p['abandoned']} abandoned of {p['total']}")
