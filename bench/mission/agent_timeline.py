"""One agent's pose and foot contacts over a stretch of sim time, read from a run's recording (run.mcap).

What a fall looks like from the outside: the pelvis position, height and roll/pitch/yaw (odom, the sim's
ground truth) and, for a biped, which feet touch and where the centre of pressure is (contact), every
``--every`` periods.

    ./urts exec python bench/mission/agent_timeline.py RUN_DIR /team_1/biped_2 46.5 48.6 [--every 5]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def timeline(recording: Path, namespace: str, t0: float, t1: float, every: int):
    """{t: [text per stream]} for the periods in [t0, t1] whose index is a multiple of ``every``."""
    from mcap_ros2.reader import read_ros2_messages

    from urts_common.frames import euler_from_quaternion

    rows = {}
    with open(recording, "rb") as stream:
        for m in read_ros2_messages(stream, topics=[f"{namespace}/odom", f"{namespace}/contact"]):
            stamp = m.ros_msg.header.stamp
            t = stamp.sec + stamp.nanosec * 1e-9
            if not t0 <= t <= t1 or round(t * 100) % every:
                continue
            if m.channel.topic.endswith("/odom"):
                p, q = m.ros_msg.pose.pose.position, m.ros_msg.pose.pose.orientation
                roll, pitch, yaw = np.degrees(euler_from_quaternion([q.x, q.y, q.z, q.w]))
                text = f"x {p.x:.3f} y {p.y:.3f} z {p.z:.3f} roll {roll:6.1f} pitch {pitch:6.1f} yaw {yaw:6.1f}"
            else:
                c = m.ros_msg
                text = f"feet L{int(c.left_contact)} R{int(c.right_contact)} CoP ({c.zmp.x:.3f}, {c.zmp.y:.3f})"
            rows.setdefault(round(t, 2), []).append(text)
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("namespace")
    parser.add_argument("t0", type=float)
    parser.add_argument("t1", type=float)
    parser.add_argument("--every", type=int, default=5, help="print every Nth period (default 5: 50 ms)")
    args = parser.parse_args(argv)
    for t, texts in sorted(timeline(args.run_dir / "run.mcap", args.namespace, args.t0, args.t1, args.every).items()):
        print(f"{t:7.2f}  " + " | ".join(sorted(texts)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
