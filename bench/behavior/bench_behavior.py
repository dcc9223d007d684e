"""Cost of the behaviour layer per input, and of segmenting planner-sized paths.

    ./urts exec .venv/bin/python bench/behavior/bench_behavior.py

Paths are sampled at the path planner's default 0.1 m resolution. A
"coverage" route is a 20-leg lawnmower (the biped search routes); each leg
end is a search waypoint, so it also exercises the look-around stops.
"""

import time

import numpy as np

from urts_behavior.core.behaviors import AgentKind, Behavior, TaskKind
from urts_behavior.core.machine import AgentPose, BehaviorMachine
from urts_behavior.core.segmentation import segment_plan
from urts_behavior.core.task import TaskSpec


def densify(corners, step=0.1):
    pts = [corners[0]]
    for a, b in zip(corners[:-1], corners[1:]):
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        pts += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.array(pts)


def lawnmower(legs=20, length=10.0, spacing=1.0):
    corners = []
    for k in range(legs):
        xs = (0.0, length) if k % 2 == 0 else (length, 0.0)
        corners += [np.array([xs[0], k * spacing, 0.0]), np.array([xs[1], k * spacing, 0.0])]
    return np.array(corners)


def timed(fn, repeats):
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return np.median(samples), np.percentile(samples, 95)


def main():
    straight = densify(np.array([[0.0, 0, 0], [100.0, 0, 0]]))
    corners = lawnmower()
    coverage = densify(corners)
    report = []
    for name, path, stops in (("straight 100 m", straight, ()), ("coverage 20 legs", coverage, corners)):
        med, p95 = timed(lambda: segment_plan(path, moving=Behavior.WALKING, start_yaw=0.0, stops=stops), 30)
        n = len(segment_plan(path, moving=Behavior.WALKING, start_yaw=0.0, stops=stops))
        report.append(
            f"segment_plan {name} ({len(path)} poses -> {n} segments): median {med * 1e3:.2f} ms, "
            f"p95 {p95 * 1e3:.2f} ms"
        )

    def ready():
        """A biped with a search task over the coverage route, waiting for its plan."""
        machine = BehaviorMachine(AgentKind.BIPED, 0.0, pose=AgentPose(np.array([0.0, 0.0, 0.3])))
        machine.on_task(TaskSpec("s", TaskKind.SEARCH, corners[1:]), 0.0)
        return machine

    machines = [ready() for _ in range(30)]
    med, p95 = timed(lambda: machines.pop().on_plan(coverage, 0.1), 30)
    report.append(
        f"on_plan coverage (search task, {len(corners) - 1} waypoints): median {med * 1e3:.2f} ms, "
        f"p95 {p95 * 1e3:.2f} ms"
    )

    m = ready()
    m.on_plan(coverage, 0.1)
    t = [0.1]

    def odom_reference_tick():
        t[0] += 0.01
        m.on_reference(t[0])
        m.on_odom(AgentPose(np.array([0.3, 0.0, 0.3])), t[0])
        m.tick(t[0])

    med, p95 = timed(odom_reference_tick, 2000)
    report.append(
        f"on_reference + on_odom + tick while walking: median {med * 1e6:.0f} us, p95 {p95 * 1e6:.0f} us "
        f"(still {m.state.name} after {t[0]:.0f} s)"
    )
    print("\n".join(report))


if __name__ == "__main__":
    main()
