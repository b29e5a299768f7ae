"""MAVLink 2 signing: key derivation, signed links, unsigned and wrongly signed packets refused."""

from __future__ import annotations

import hashlib
import logging
import time

import pytest

from uav_fleet_planner.core.vehicle import VehicleState as S
from uav_fleet_planner.backends.mavlink import MavlinkBackend
from uav_fleet_planner.mavlink import mavutil
from uav_fleet_planner.mavlink.mission import build_mission
from uav_fleet_planner.mavlink.protocol import CommandError, send_command, upload_mission
from uav_fleet_planner.mavlink.signing import SigningKey

mav = mavutil.mavlink
KEY = SigningKey.from_secret("correct horse battery staple")


def test_key_derivation_and_hidden_repr():
    assert KEY.key == hashlib.sha256(b"correct horse battery staple").digest()
    hexkey = "ab" * 32
    assert SigningKey.from_secret(hexkey).key == bytes.fromhex(hexkey)
    assert SigningKey.from_secret(b"\x01" * 32).key == b"\x01" * 32
    for text in (repr(KEY), str(KEY), f"{KEY}"):
        assert KEY.key.hex() not in text and "hidden" in text
    with pytest.raises(ValueError):
        SigningKey(b"short")


def test_signed_link_works(port, vehicle, gcs, route):
    link = gcs(port, signing_key=KEY)
    emu = vehicle(port, signing_key=KEY, gps_fix_delay_s=0.0)
    assert link.wait_heartbeat(3)
    plan = build_mission(route())
    upload_mission(link, plan.items)
    assert len(emu.mission) == len(plan.items)
    assert emu.conn.mav.signing.goodsig_count > len(plan.items)  # everything it heard was signed
    assert link.conn.mav.signing.goodsig_count > 0 and link.signatures_rejected == 0


@pytest.mark.parametrize("gcs_key", [None, SigningKey.from_secret("wrong key")])
def test_unsigned_or_wrongly_signed_refused(port, vehicle, gcs, until, gcs_key):
    link = gcs(port, signing_key=gcs_key)
    emu = vehicle(port, signing_key=KEY, gps_fix_delay_s=0.0)
    assert until(lambda: link.conn.clients, 2.0)  # the vehicle's first packet arrived (signed or not)
    with pytest.raises(CommandError, match="no COMMAND_ACK"):
        send_command(link, mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), timeout=0.3, retries=2)
    assert not emu.armed and emu.received.get("COMMAND_LONG", 0) == 0
    assert emu.signatures_rejected >= 3  # the 3 commands (and the GCS heartbeats)
    if gcs_key is not None:  # the vehicle's packets are refused by the wrongly keyed GCS too
        assert link.heartbeat_age() is None and link.signatures_rejected > 0


def test_signed_vehicle_ignores_unsigned_backend(port, vehicle, route):
    vehicle(port, signing_key=KEY)
    b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", command_timeout_s=0.3, command_retries=1)
    try:
        b.load_route(route(), 0.0)
        deadline = time.monotonic() + 5
        while b.step(0.0).state != S.FAILED and time.monotonic() < deadline:
            time.sleep(0.05)
        st = b.step(0.0)
        # it hears the vehicle, but its unsigned stream request is never answered
        assert st.state == S.FAILED and "MAV_CMD_SET_MESSAGE_INTERVAL: no COMMAND_ACK" in st.detail
        assert b.link.heartbeat_age() is not None
    finally:
        b.close()


def test_backend_with_signing_never_logs_key(port, vehicle, route, caplog):
    vehicle(port, signing_key=KEY, gps_fix_delay_s=0.0)
    secret = "correct horse battery staple"
    with caplog.at_level(logging.DEBUG):
        b = MavlinkBackend("uav_1", f"udpin:127.0.0.1:{port}", signing_key=secret)
        try:
            b.load_route(route(), 0.0)
            deadline = time.monotonic() + 5
            while b._plan is None and time.monotonic() < deadline:
                time.sleep(0.05)
            st = b.step(0.0)
            assert st.state == S.IDLE and b._plan is not None, st.detail
            assert secret not in repr(vars(b)) and KEY.key.hex() not in repr(vars(b))
        finally:
            b.close()
    assert secret not in caplog.text and KEY.key.hex() not in caplog.text
