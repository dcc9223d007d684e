"""How soon a biped standing still takes its first step after a decision to walk or turn (issue 10, item 3).

Reads a run's recording (run.mcap, written by every ``./urts run``) with the mcap_ros2 decoder: each
biped's ``behavior`` (WALKING and TURNING decisions, stamped with the sim time they were decided at) and its
``contact`` (the sim's foot contacts, every period) and ``measurement`` (its joints). A decision counts when
the biped stood still for the 0.5 s before it, both feet down and every joint slower than 0.05 rad/s (a
decision during a walk, or during the start of one, is spliced and has no "first step" of its own), the 1 s
stand-up from the spawn crouch is over, and the behaviour changed into WALKING or TURNING (a behaviour node
that sends WALKING again with a new path changes a running decision); its delay is the sim time from the
decision's stamp to the first period with a foot off the ground.

    ./urts exec python bench/mission/first_step.py RUN_DIR [RUN_DIR ...]
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

STANDING_BEFORE_S = 0.5
#: Joints slower than this (rad/s) in that time: no pattern is running.
STILL_JOINT_RATE = 0.05
#: Decisions before this sim time wait for the stand-up from the spawn crouch (SequencerParams.stand_up).
STAND_UP_S = 1.0
MOVING = ("WALKING", "TURNING")


def first_steps(recording: Path):
    """[(biped namespace, behaviour name, decision stamp s, delay to the first lift-off s or None)]."""
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    from urts_interfaces.msg import BehaviorState

    names = {getattr(BehaviorState, n): n for n in MOVING}
    # lifted, moving: ns -> [(t, a foot off the ground)], [(t, a joint moving)]; previous: ns -> behaviour
    decisions, lifted, moving, previous = [], {}, {}, {}
    with open(recording, "rb") as stream:
        channels = make_reader(stream).get_summary().channels.values()
        wanted = [
            c.topic
            for c in channels
            if "biped" in c.topic and c.topic.endswith(("/behavior", "/contact", "/measurement"))
        ]
        stream.seek(0)
        for m in read_ros2_messages(stream, topics=wanted):
            topic = m.channel.topic
            ns = topic.rsplit("/", 1)[0]
            stamp = m.ros_msg.header.stamp
            t = stamp.sec + stamp.nanosec * 1e-9
            if topic.endswith("/behavior"):
                if m.ros_msg.behavior in names and previous.get(ns) not in names:
                    decisions.append((ns, names[m.ros_msg.behavior], t))
                previous[ns] = m.ros_msg.behavior
            elif topic.endswith("/contact"):
                lifted.setdefault(ns, []).append((t, not (m.ros_msg.left_contact and m.ros_msg.right_contact)))
            else:
                moving.setdefault(ns, []).append((t, max(abs(v) for v in m.ros_msg.velocity) > STILL_JOINT_RATE))
    contacts_by_ns = {ns: sorted(set(rows)) for ns, rows in lifted.items()}
    found = []
    for ns, name, t_d in decisions:
        contacts = contacts_by_ns.get(ns, [])
        before = [off for t, off in contacts if t_d - STANDING_BEFORE_S <= t <= t_d]
        before += [busy for t, busy in moving.get(ns, []) if t_d - STANDING_BEFORE_S <= t <= t_d]
        if not before or any(before) or t_d < STAND_UP_S:
            continue  # walking already (or starting to), no data, or standing up
        after = [t for t, off in contacts if t > t_d and off]
        found.append((ns, name, t_d, after[0] - t_d if after else None))
    return found


def main(argv=None) -> int:
    runs = [Path(a) for a in (argv if argv is not None else sys.argv[1:])]
    if not runs:
        print(__doc__, file=sys.stderr)
        return 2
    delays = []
    for run in runs:
        for ns, name, t_d, delay in first_steps(run / "run.mcap"):
            text = "no step before the run ended" if delay is None else f"first lift-off {delay:.2f} s later"
            print(f"{run.name} {ns}: {name} decided at {t_d:.2f} s from standing: {text}")
            if delay is not None:
                delays.append(delay)
    if delays:
        print(
            f"\n{len(delays)} decisions from standing: delay median {statistics.median(delays):.2f} s, "
            f"min {min(delays):.2f} s, max {max(delays):.2f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
