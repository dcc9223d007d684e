"""Sim-only real-time factor: physics plus ROS publishing, no controllers.

For each scenario, starts the real sim_bridge node (free-running, zero
commands) in its own process on a private ROS domain, lets it warm up, then
reads its /diagnostics real-time factor (sim seconds per wall second over
about one wall second each) and, independently, /clock against the wall
clock. Also times SarWorld.step alone (no ROS) for the physics share.

    ./urts exec .venv/bin/python bench/sim_rtf/run.py [--seconds 20] [--scenario FILE ...] [--solver-iterations N]

Prints one line per scenario with medians. Wall-clock RTF depends on the
machine's load, so it also prints sim seconds per CPU second of the node
process (what one uncontended core gives) and the `nproc` / load average.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
DEFAULT_SCENARIOS = [ROOT / "src" / "urts_bringup" / "scenarios" / "default.yaml", HERE / "three_teams.yaml"]


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def physics_only_rtf(scenario_path: Path, sim_seconds: float, hold_bipeds: bool):
    """(wall RTF, CPU RTF) of SarWorld.step alone, after 5 sim s of settling.

    ``hold_bipeds``: a joint PD hold of the spawn crouch, computed here each
    control period, keeps the bipeds standing and powered (awake, feet
    loaded): the physics load of a run with controllers, without their cost.
    Otherwise every command is zero, as in a run without controllers.
    """

    from urts_common.scenario import load_scenario
    from urts_sim_bridge.core.biped import Biped, crouch_pose
    from urts_sim_bridge.core.world import SarWorld

    target = crouch_pose(Biped.SPAWN_KNEE_BEND)
    with SarWorld(load_scenario(scenario_path)) as world:
        bipeds = [a for a in world.agents.values() if not a.is_uav]

        def step():
            if hold_bipeds:
                for agent in bipeds:
                    q, dq = agent.body.joints()
                    world.set_command(agent.namespace, 100.0 * (target - q) - 1.0 * dq)
            world.step()

        for _ in range(int(5.0 / world.options.control_period)):
            step()
        steps = int(sim_seconds / world.options.control_period)
        wall, cpu = time.perf_counter(), time.process_time()
        for _ in range(steps):
            step()
        sim = steps * world.options.control_period
        standing = sum(world.odom(a.namespace).position[2] > 0.25 for a in bipeds)
        return sim / (time.perf_counter() - wall), sim / (time.process_time() - cpu), standing


def node_rtf(scenario_path: Path, wall_seconds: float, domain_id: int):
    """(median diagnostics RTF, median /clock RTF over 2 s windows, sim s per CPU s of the node process)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [
        sys.executable,
        "-m",
        "urts_sim_bridge.node",
        "--ros-args",
        "-p",
        f"scenario_file:={scenario_path}",
        "-p",
        "lockstep:=false",
        "-p",
        "use_sim_time:=true",
    ]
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
        Clock,
        "/clock",
        lambda m: clocks.append((time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while not clocks and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        if not clocks:
            raise RuntimeError(
                f"no /clock from sim_bridge: {proc.stderr.read() if proc.poll() is not None else 'timeout'}"
            )
        warm_until = time.monotonic() + 3.0
        rtfs.clear()
        end = warm_until + wall_seconds
        cpu_start = None
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
            if time.monotonic() < warm_until:
                rtfs.clear()
            elif cpu_start is None:
                cpu_start, sim_start = cpu_seconds(proc.pid), clocks[-1][1]
        cpu_rtf = (clocks[-1][1] - sim_start) / (cpu_seconds(proc.pid) - cpu_start)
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
    return statistics.median(rtfs), statistics.median(clock_rtfs), cpu_rtf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds", type=float, default=20.0, help="wall seconds measured per scenario (after 3 s warm-up)"
    )
    parser.add_argument(
        "--scenario", type=Path, action="append", help="scenario YAML (repeatable); default: default + three_teams"
    )
    parser.add_argument(
        "--solver-iterations", type=int, help="override physics.solver_iterations (on a temporary copy)"
    )
    args = parser.parse_args()
    from urts_common.scenario import load_scenario

    print(f"nproc {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}")
    scratch = tempfile.TemporaryDirectory(prefix="sim_rtf_")
    for k, path in enumerate(args.scenario or DEFAULT_SCENARIOS):
        if args.solver_iterations:
            data = yaml.safe_load(Path(path).read_text())
            data.setdefault("physics", {})["solver_iterations"] = args.solver_iterations
            path = Path(scratch.name) / Path(path).name
            path.write_text(yaml.safe_dump(data))
        scenario = load_scenario(path)
        zero_wall, zero_cpu, _ = physics_only_rtf(path, sim_seconds=5.0, hold_bipeds=False)
        hold_wall, hold_cpu, standing = physics_only_rtf(path, sim_seconds=5.0, hold_bipeds=True)
        diag, clock, node_cpu = node_rtf(path, args.seconds, domain_id=10 + (os.getpid() + k) % 90)
        print(
            f"{scenario.name}: {len(scenario.agents())} agents, dt {scenario.physics.dt * 1e3:g} ms, "
            f"{scenario.physics.solver_iterations} solver iterations\n"
            f"  node, zero commands:       RTF median {diag:.2f} (diagnostics), {clock:.2f} (/clock); "
            f"{node_cpu:.2f} sim s per node CPU s\n"
            f"  physics only, zero cmds:   RTF {zero_wall:.2f} wall, {zero_cpu:.2f} per CPU s\n"
            f"  physics only, PD standing: RTF {hold_wall:.2f} wall, {hold_cpu:.2f} per CPU s "
            f"({standing}/{len(scenario.agents()) - len(scenario.teams)} bipeds standing at the end)"
        )


if __name__ == "__main__":
    main()
