"""An independent MAVLink peer playing a PX4 autopilot for tests/mavlink.rs, with the ordinary
pymavlink from PyPI: heartbeats as a PX4 quadrotor, LOCAL_POSITION_NED at 50 Hz, every command
acknowledged, then silence (a dead autopilot) from --silent-at on. It records what the agent sends
and prints it as one JSON object when done.

The link: UDP to --port (the agent listens), or with --link tcp a TCP port it listens on, or with
--link serial a pseudo-terminal pair bridged to one it opens as a serial port (pyserial), the
agent opening the other; for those two it first prints one line, "ready ADDRESS", the agent's
end."""

import argparse
import json
import os
import pty
import select
import socket
import threading
import time
import tty

# PX4 speaks MAVLink 2; pymavlink starts in 1 unless told.
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

PX4_OFFBOARD = 6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--link", choices=["udp", "tcp", "serial"], default="udp")
    ap.add_argument("--port", type=int)
    ap.add_argument("--silent-at", type=float, required=True)
    ap.add_argument("--until", type=float, required=True)
    a = ap.parse_args()
    ours = dict(source_system=1, source_component=1, dialect="common")
    if a.link == "udp":
        link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{a.port}", **ours)
    elif a.link == "tcp":
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        link = mavutil.mavlink_connection(f"tcpin:127.0.0.1:{port}", **ours)
        ready(f"tcpout:127.0.0.1:{port}")
    else:
        mine, theirs = bridged_ptys()
        link = mavutil.mavlink_connection(mine, baud=921600, **ours)
        ready(f"serial:{theirs}:921600")
    mav = link.mav
    t0 = time.monotonic()
    now = lambda: time.monotonic() - t0
    next_hb = 0.0
    next_pos = 0.0
    mode = 3  # POSCTL
    armed = False
    seen = {"heartbeats": [], "setpoints": [], "commands": []}
    while now() < a.until:
        t = now()
        alive = t < a.silent_at
        if alive and t >= next_hb:
            next_hb += 1.0
            base = mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            if armed:
                base |= mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            mav.heartbeat_send(
                mavutil.mavlink.MAV_TYPE_QUADROTOR,
                mavutil.mavlink.MAV_AUTOPILOT_PX4,
                base,
                mode << 16,
                mavutil.mavlink.MAV_STATE_ACTIVE,
            )
        if alive and t >= next_pos:
            next_pos += 0.02
            # Hovering 2 m north of its EKF origin, 20 m up.
            mav.local_position_ned_send(int(t * 1000), 2.0, 0.0, -20.0, 0.0, 0.0, 0.0)
        msg = link.recv_match(blocking=True, timeout=0.005)
        if msg is None:
            continue
        kind = msg.get_type()
        t = now()
        if kind == "HEARTBEAT":
            seen["heartbeats"].append({"t": t, "type": msg.type, "autopilot": msg.autopilot})
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            seen["setpoints"].append(
                {
                    "t": t,
                    "mask": msg.type_mask,
                    "frame": msg.coordinate_frame,
                    "target": msg.target_system,
                    "p": [msg.x, msg.y, msg.z],
                    "v": [msg.vx, msg.vy, msg.vz],
                }
            )
        elif kind == "COMMAND_LONG":
            seen["commands"].append({"t": t, "command": msg.command, "p1": msg.param1, "p2": msg.param2})
            if not alive:
                continue
            if msg.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE and int(msg.param2) == PX4_OFFBOARD:
                mode = PX4_OFFBOARD
            if msg.command == mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                armed = msg.param1 >= 0.5
            mav.command_ack_send(msg.command, mavutil.mavlink.MAV_RESULT_ACCEPTED)
    print(json.dumps(seen))


def ready(address):
    print(f"ready {address}", flush=True)


def bridged_ptys():
    """Two pseudo-terminals whose master ends are copied into each other: what is written to one
    slave is read from the other, as over a serial cable. Returns the two slaves' paths."""
    (ma, sa), (mb, sb) = pty.openpty(), pty.openpty()
    for fd in (sa, sb):
        tty.setraw(fd)

    def copy():
        while True:
            for fd in select.select([ma, mb], [], [])[0]:
                try:
                    data = os.read(fd, 4096)
                except OSError:
                    return
                os.write(mb if fd == ma else ma, data)

    threading.Thread(target=copy, daemon=True).start()
    return os.ttyname(sa), os.ttyname(sb)


if __name__ == "__main__":
    main()
