"""Sim-only real-time factor: physics plus ROS publishing, no controllers.

For each scenario, starts the real sim_bridge node (free-running, zero
commands) in its own process on a private ROS domain, lets it warm up, then
reads its /diagnostics real-time factor (sim seconds per wall second over
about one wall second each) and, independently, /clock against the wall
clock. Also times SarWorld.step alone (no ROS) for the physics share.

    ./urts exec .venv/bin/python bench/sim_rtf/run.py [--seconds 20] [--scenario FILE ...]

Prints one line per scenario with medians; the machine's load matters, so
run it on an idle machine and quote the `nproc` / load average it prints.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
DEFAULT_SCENARIOS = [ROOT / "src" / "urts_bringup" / "scenarios" / "default.yaml", HERE / "three_teams.yaml"]


def physics_only_rtf(scenario_path: Path, sim_seconds: float) -> float:
    from urts_common.scenario import load_scenario
    from urts_sim_bridge.core.world import SarWorld

    with SarWorld(load_scenario(scenario_path)) as world:
        for _ in range(50):  # let the unpowered bipeds settle first, as in the node run
            world.step()
        steps = int(sim_seconds / world.options.control_period)
        start = time.perf_counter()
        for _ in range(steps):
            world.step()
        return steps * world.options.control_period / (time.perf_counter() - start)


def node_rtf(scenario_path: Path, wall_seconds: float, domain_id: int):
    """(median diagnostics RTF, median /clock RTF over 2 s windows, agents)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "urts_sim_bridge.node", "--ros-args", "-p", f"scenario_file:={scenario_path}", "-p", "lockstep:=false", "-p", "use_sim_time:=true"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("sim_rtf_bench", context=context)
    rtfs, clocks = [], []
    node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda m: rtfs.extend(float(kv.value) for s in m.status for kv in s.values if kv.key == "real_time_factor"),
        QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE),
    )
    node.create_subscription(
        Clock, "/clock", lambda m: clocks.append((time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)), QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    )
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while not clocks and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        if not clocks:
            raise RuntimeError(f"no /clock from sim_bridge: {proc.stderr.read() if proc.poll() is not None else 'timeout'}")
        warm_until = time.monotonic() + 3.0
        rtfs.clear()
        end = warm_until + wall_seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
            if time.monotonic() < warm_until:
                rtfs.clear()
    finally:
        proc.send_signal(2)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    window = [(w, s) for w, s in clocks if w >= warm_until]
    clock_rtfs = []
    i = 0
    for j in range(len(window)):
        if window[j][0] - window[i][0] >= 2.0:
            clock_rtfs.append((window[j][1] - window[i][1]) / (window[j][0] - window[i][0]))
            i = j
    return statistics.median(rtfs), statistics.median(clock_rtfs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall seconds measured per scenario (after 3 s warm-up)")
    parser.add_argument("--scenario", type=Path, action="append", help="scenario YAML (repeatable); default: default + three_teams")
    args = parser.parse_args()
    from urts_common.scenario import load_scenario

    print(f"nproc {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}")
    for k, path in enumerate(args.scenario or DEFAULT_SCENARIOS):
        scenario = load_scenario(path)
        physics = physics_only_rtf(path, sim_seconds=5.0)
        diag, clock = node_rtf(path, args.seconds, domain_id=150 + (os.getpid() + k) % 40)
        print(
            f"{scenario.name}: {len(scenario.agents())} agents, dt {scenario.physics.dt * 1e3:g} ms, "
            f"{scenario.physics.solver_iterations} solver iterations: physics-only RTF {physics:.2f}, "
            f"node RTF median (diagnostics) {diag:.2f}, (/clock, 2 s windows) {clock:.2f}"
        )


if __name__ == "__main__":
    main()
