"""``./urts run [SCENARIO.yaml] [--duration SIM_SECONDS]``: validate, start every node, supervise, stop cleanly.

The run ends when the ground station reports the mission complete (the area
seen >= 95 % of the free area and every found victim served), when no agent
can finish it, or at the duration (``mission_end``). Each run writes
summary.json, report.json, mission.png, run.mcap and report.html (from the
recording, ``urts_bringup.report``) to its --out folder.

A child that dies during the run is noticed within a tenth of a second
(the supervision loop polls every child each pass) and handled by its node's
crash policy (``urts_bringup.crash_policy``, ``--on-crash``): started again
with the same arguments, the run stopped, or the run going on without it.

``--compose`` runs several nodes in one process, spun by one executor
(``urts_common.node_main.run_composed``): one per agent, or every node but the
sim bridge and the recorder in one. Each is still its own node on the graph,
with its own name, namespace and parameters. Such a process is the unit of the
crash policy: the strictest of its nodes' (``crash_policy.process_policy``).

Exit codes: 0 the mission completed; 3 it did not (the duration ran out
first, or no agent could finish it; summary.json says which);
2 a bad scenario, bad arguments, or a part of the mission already running
on this domain and host (``domain_lock``): nothing started; 1 a child died
and its policy (or its respawn limit) stopped the run; 130 / 143
interrupted by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path

from urts_bringup.crash_policy import (
    CONTINUE,
    DEFAULT_POLICIES,
    RESPAWN,
    after_exit,
    parse_override,
    policies_for,
    process_policy,
)
from urts_bringup.domain_lock import DomainInUse, lock_domain, release
from urts_bringup.mission_end import mission_end
from urts_bringup.node_plan import (
    COMPOSE_AGENT,
    COMPOSE_MODES,
    GROUND,
    RECORDER,
    group_nodes,
    only_parts,
    plan_nodes,
)
from urts_bringup.processes import Supervisor, exit_description, python_argv
from urts_bringup.report import build_report
from urts_bringup.run_report import RunOutcome, write_report
from urts_common.node_main import composed_args
from urts_common.scenario import ScenarioError, default_scenario_path, load_scenario

#: Wall seconds to wait for the sim's first /clock before calling the start failed.
CLOCK_START_TIMEOUT = 90.0
#: Wall seconds without /clock after which a run without the ground (--only) takes the ground for gone: longer than
#: the sim's lockstep watchdog (5 s) and its pauses for a respawned node.
GROUND_SILENCE_S = 30.0
EXIT_BAD_INPUT = 2
#: Wall seconds the monitor keeps reading once the run has ended, before the nodes are stopped
MONITOR_DRAIN_S = 0.5
#: The recording's name in the --out folder (recorder_node).
RECORDING_FILE = "run.mcap"
#: Nice increment of the children no lockstep period waits for, and of the launcher once it has started them: on
#: a saturated 2-core machine the sim was off its core about half of each period (docs/BENCHMARKS.md, "Session 9").
BACKGROUND_NICENESS = 5
#: How the nodes are put into processes (node_plan.COMPOSE_MODES): one per agent gave a higher real-time factor than
#: a process per node in every quiet run, for 8-28 % less CPU (docs/BENCHMARKS.md, "Session 10: composition").
DEFAULT_COMPOSE = COMPOSE_AGENT
#: A child's log lines as the launcher prints them after its label; a composed child's also name their node
#: (rcutils' logger name, e.g. team_1.biped_2.controller). RCUTILS_CONSOLE_OUTPUT_FORMAT, when set, wins.
LOG_FORMAT = "[{severity}] {message}"
COMPOSED_LOG_FORMAT = "[{severity}] [{name}] {message}"


class Console:
    """Child log lines above, one live progress line below (on a TTY only)."""

    def __init__(self, stream=sys.stdout):
        self.stream = stream
        self.tty = stream.isatty()
        self.lock = threading.Lock()
        self.status = ""

    def line(self, text: str) -> None:
        with self.lock:
            if self.tty and self.status:
                self.stream.write("\r\033[K")
            self.stream.write(text + "\n")
            if self.tty and self.status:
                self.stream.write(self.status)
            self.stream.flush()

    def progress(self, text: str) -> None:
        with self.lock:
            self.status = text
            if self.tty:
                self.stream.write("\r\033[K" + text)
                self.stream.flush()

    def clear(self) -> None:
        with self.lock:
            if self.tty and self.status:
                self.stream.write("\r\033[K")
                self.stream.flush()
            self.status = ""


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="urts run", description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", help="scenario YAML (default: the built-in default scenario)")
    parser.add_argument(
        "--duration",
        type=float,
        help="sim seconds at most: a mission not complete by then stops with exit 3 (default: the scenario's)",
    )
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for every node (default: $ROS_DOMAIN_ID or 0)")
    parser.add_argument(
        "--seed",
        type=int,
        help="seed for wind gusts and the sampling planners (default: the "
        "scenario's); the run's scenario is then written to the --out folder",
    )
    parser.add_argument(
        "--out",
        type=Path,
        help="folder for report.json, mission.png and run.mcap (default: out/run-<scenario>-<date-time>)",
    )
    parser.add_argument("--no-record", action="store_true", help="do not record the run's topics to run.mcap")
    parser.add_argument(
        "--record-topics",
        default="",
        metavar="T1,T2",
        help="record only these topics (comma-separated; default: every topic)",
    )
    parser.add_argument(
        "--background-niceness",
        type=int,
        default=BACKGROUND_NICENESS,
        metavar="N",
        help="nice increment of the processes without a node that a lockstep period waits for "
        "(recorder, viewer, task allocator; with --compose none also behaviour, path planners) "
        f"and of the launcher itself; 0: none (default: {BACKGROUND_NICENESS})",
    )
    parser.add_argument(
        "--on-crash",
        action="append",
        default=[],
        metavar="NODE=POLICY",
        help="what to do when NODE dies: respawn:N (start it again, at most N times), shutdown (stop "
        "the run) or continue (go on without it). NODE: a node name, for every agent's (e.g. "
        "controller), or one node's label (/team_1/biped_2/controller); repeatable, a later one "
        "wins. Defaults: " + ", ".join(f"{n}={p}" for n, p in DEFAULT_POLICIES.items()),
    )
    parser.add_argument(
        "--compose",
        choices=COMPOSE_MODES,
        default=DEFAULT_COMPOSE,
        help="nodes per process: none (each node its own), agent (one process per agent), all-but-sim "
        "(every node but the sim bridge and the recorder in one); a composed process is "
        "respawned, stopped or let go as a whole, by the strictest of its nodes' policies "
        f"(default: {DEFAULT_COMPOSE})",
    )
    parser.add_argument(
        "--only",
        default="",
        metavar="PART,PART",
        help="start only these parts of the mission, to spread it over hosts that share a DDS domain: "
        f"{GROUND} (the sim bridge, ground station, viewer and recorder) and teams (team_1, ...); the "
        "other hosts run the rest (README, 'A mission on two hosts'). A run without the ground records "
        f"nothing and ends when the ground's /clock stops for {GROUND_SILENCE_S:g} wall s (default: every part)",
    )
    args = parser.parse_args(argv)
    args.only = [part.strip() for part in args.only.split(",") if part.strip()]
    try:
        args.on_crash = [parse_override(text) for text in args.on_crash]
    except ValueError as exc:
        parser.error(f"--on-crash: {exc}")
    if not 0 <= args.background_niceness <= 19:
        parser.error(f"--background-niceness must be in 0..19, got {args.background_niceness}")
    if args.duration is not None and not args.duration > 0:
        parser.error(f"--duration must be positive, got {args.duration}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        parser.error(f"--domain-id must be in 0..232, got {args.domain_id}")
    if args.seed is not None and args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    bad_topics = [t for t in args.record_topics.split(",") if t.strip() and not t.strip().startswith("/")]
    if bad_topics:
        parser.error(f"--record-topics: {', '.join(bad_topics)}: topic names must be absolute (start with /)")
    if args.no_record and args.record_topics:
        parser.error("--record-topics and --no-record exclude each other")
    return args


def reseeded(path: str, seed: int, out_dir: Path) -> str:
    """A copy of the scenario at ``path`` with ``seed`` in ``out_dir``, which every node then reads."""
    import yaml

    document = yaml.safe_load(Path(path).read_text())
    document["seed"] = seed
    out_dir.mkdir(parents=True, exist_ok=True)
    copy = out_dir / "scenario.yaml"
    copy.write_text(f"# {path} with seed {seed} (urts run --seed)\n" + yaml.safe_dump(document, sort_keys=False))
    return str(copy.resolve())


def child_env(domain_id: int | None) -> dict:
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_DOMAIN_ID", "0")
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_CONSOLE_OUTPUT_FORMAT", LOG_FORMAT)
    return env


def start_process(supervisor: Supervisor, label: str, members, policies, env: dict, background_niceness: int):
    """Start the process of the nodes ``members`` (node_plan.group_nodes): one node's own main, or several nodes
    composed. Only a process without a node that a lockstep period waits for runs nicer."""
    niceness = 0 if any(spec.on_lockstep_path for spec in members) else background_niceness
    agent = next((spec.namespace for spec in members if spec.on_lockstep_path and spec.namespace), None)
    if len(members) == 1:
        spec = members[0]
        argv = python_argv(spec.module, spec.ros_args())
        return supervisor.start(label, argv, policies[spec.label], niceness, lockstep_agent=agent)
    argv = python_argv(
        "urts_common.node_main", composed_args([(s.code, s.ros_args()) for s in members]), "run_composed"
    )
    if env["RCUTILS_CONSOLE_OUTPUT_FORMAT"] == LOG_FORMAT:
        env = dict(env, RCUTILS_CONSOLE_OUTPUT_FORMAT=COMPOSED_LOG_FORMAT)
    policy = process_policy(policies[s.label] for s in members)
    return supervisor.start(label, argv, policy, niceness, env, lockstep_agent=agent)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    path = str(Path(args.scenario).resolve()) if args.scenario else default_scenario_path()
    try:
        scenario = load_scenario(path)
        out_dir = args.out or Path("out") / f"run-{scenario.name}-{time.strftime('%Y%m%d-%H%M%S')}"
        if args.seed is not None:
            path = reseeded(path, args.seed, out_dir)
            scenario = load_scenario(path)
    except ScenarioError as exc:
        print(f"urts run: invalid scenario, nothing started:\n{exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    duration = args.duration if args.duration is not None else scenario.duration

    env = child_env(args.domain_id)
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    ground = not args.only or GROUND in args.only
    record_to = None if args.no_record or not ground else str((out_dir / RECORDING_FILE).resolve())
    nodes, missing = plan_nodes(scenario, path, record_to, args.record_topics)
    if args.only:
        try:
            nodes = only_parts(nodes, scenario, args.only)
        except ValueError as exc:
            print(f"urts run: {exc}; nothing started", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        policies = policies_for(((spec.name, spec.label) for spec in nodes), args.on_crash)
    except ValueError as exc:
        print(f"urts run: {exc}; nothing started", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        domain_locks = lock_domain(env["ROS_DOMAIN_ID"], (spec.part for spec in nodes))
    except DomainInUse as exc:
        print(f"urts run: {exc}; nothing started", file=sys.stderr)
        return EXIT_BAD_INPUT
    if record_to:
        out_dir.mkdir(parents=True, exist_ok=True)
    console = Console()
    agents = scenario.agents()
    console.line(
        f"[launcher] scenario {scenario.name!r} ({path}): {len(scenario.teams)} team(s), "
        f"{len(agents)} agents, {len(scenario.victims)} victims; duration {duration:g} sim s; "
        f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}"
    )
    if missing:
        console.line(f"[launcher] not implemented yet, not started: {', '.join(missing)}")

    #: why the run ends, and when the stop began (the signal's arrival, or the supervisor's decision)
    stop_reason = {"signal": None, "end": "", "at": None}

    def on_signal(signum, _frame):
        stop_reason["signal"] = signum
        if stop_reason["at"] is None:
            stop_reason["at"] = time.monotonic()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    from urts_bringup.monitor import Monitor  # rclpy import after validation: bad input fails fast

    monitor = Monitor([a.namespace for a in agents])
    supervisor = Supervisor(env, console.line)
    wall0 = time.monotonic()
    code = 0
    crashes: list[str] = []  # one line per child that died during the run, for summary.json
    try:
        for label, members in group_nodes(nodes, args.compose):
            child = start_process(supervisor, label, members, policies, env, args.background_niceness)
            composed = f"; nodes {', '.join(s.label for s in members)}" if len(members) > 1 else ""
            console.line(f"[launcher] started {label} (pid {child.pid}), on crash: {child.policy}{composed}")
        os.nice(args.background_niceness)
        silence = None if ground else GROUND_SILENCE_S
        code = supervise(supervisor, monitor, console, stop_reason, duration, agents, wall0, crashes, silence)
        monitor.drain(MONITOR_DRAIN_S)
    finally:
        console.clear()
        stopping_since = stop_reason["at"] or time.monotonic()
        report = supervisor.stop_all(last=[spec.label for spec in nodes if spec.name == RECORDER])
        for line in report:
            console.line(f"[launcher] {line}")
        console.line(f"[launcher] every node stopped {time.monotonic() - stopping_since:.2f} s after the stop began")
        release(domain_locks)  # the domain is free for another run while this one writes its report
        progress = monitor.progress
        wall = time.monotonic() - wall0
        console.line(summary(scenario, progress, monitor.recording, wall, stop_reason["end"], crashes))
        outcome = RunOutcome(
            scenario, monitor.recording, progress.sim_time, wall, code, progress.mission, stop_reason["end"], crashes
        )
        written = write_report(out_dir, outcome)
        if record_to and Path(record_to).exists():
            if stop_reason["signal"] is None:
                console.line("[launcher] building report.html and summary.json from run.mcap ...")
                written += build_report(
                    out_dir,
                    scenario,
                    {
                        "exit_code": code,
                        "end_reason": stop_reason["end"],
                        "wall_time_s": round(wall, 3),
                        "crashes": crashes,
                    },
                )
            else:  # interrupted: out at once (reading the recording takes seconds)
                console.line(f"[launcher] interrupted: report.html not built; ./urts report {out_dir} builds it")
            written.append(Path(record_to))
        console.line(f"[launcher] report: {', '.join(str(p) for p in written)}")
        if not monitor.close():
            console.line("[launcher] the launcher's own DDS teardown did not end; exiting without it")
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    return code


def supervise(
    supervisor, monitor, console, stop_reason, duration, agents, wall0, crashes: list[str], silence: float | None
) -> int:
    """Watch the children and the mission until the run ends; its exit code. ``silence``: wall s without /clock
    after which the ground is taken for gone (a run without it, --only), or None."""
    last_report = 0.0
    while True:
        monitor.spin_once(0.1)
        progress = monitor.progress
        if stop_reason["signal"] is not None:
            name = signal.Signals(stop_reason["signal"]).name
            stop_reason["end"] = f"{name} received"
            console.line(f"[launcher] {name} received, stopping every node")
            return 128 + stop_reason["signal"]
        for dead in supervisor.exited():
            fatal = apply_crash_policy(supervisor, dead, console, progress.sim_time, crashes, monitor)
            if fatal:
                stop_reason["end"] = fatal
                return 1
        end = mission_end(progress.mission, progress.sim_time, duration)
        if end is not None:
            stop_reason["end"] = end.reason
            console.line(f"[launcher] {end.reason}, stopping")
            return end.code
        quiet = progress.clock_silence(time.monotonic())
        if silence is not None and quiet is not None and quiet > silence:
            stop_reason["end"] = f"no /clock from the ground for {silence:g} s: the ground is gone"
            console.line(f"[launcher] {stop_reason['end']}; stopping")
            return 1
        if progress.first_clock_wall is None and time.monotonic() - wall0 > CLOCK_START_TIMEOUT:
            stop_reason["end"] = f"no /clock from the sim bridge after {CLOCK_START_TIMEOUT:g} s"
            console.line(f"[launcher] {stop_reason['end']}; stopping")
            return 1
        mission = progress.mission
        served = f"{mission.victims_rescued}" if mission is not None else "0"
        coverage = f"{100 * mission.coverage:3.0f}%" if mission is not None else "  0%"
        status = (
            f"sim {progress.sim_time:7.2f} / {duration:g} s | RTF {progress.real_time_factor():5.2f}x | "
            f"agents {len(agents)} | seen {coverage} | victims found {len(monitor.recording.detections)}, "
            f"served {served}"
        )
        console.progress(status)
        if not console.tty and progress.sim_time - last_report >= 10.0:
            last_report = progress.sim_time
            console.line(f"[launcher] {status}")


def apply_crash_policy(supervisor, child, console, sim_time: float, crashes: list[str], monitor) -> str | None:
    """Log ``child``'s death and apply its policy; the run's end reason when the run must stop, else None. A
    respawn of a process that holds a node the lockstep waits for is announced first (``monitor``), so that the
    sim waits for the new one as for a starting one instead of stepping on with a held command."""
    death = f"{child.label} (pid {child.pid}) {exit_description(child.poll())}"
    action, why = after_exit(child.policy, child.poll(), child.respawns)
    crashes.append(f"{sim_time:.2f} sim s: {death}: {action} ({why})")
    if action == RESPAWN:
        console.line(f"[launcher] {death} at {sim_time:.2f} sim s: starting it again ({why})")
        if child.lockstep_agent is not None:
            monitor.announce_restart(child.lockstep_agent)
        supervisor.respawn(child)
        console.line(f"[launcher] started {child.label} (pid {child.pid}) again, respawn {child.respawns}")
        return None
    if action == CONTINUE:
        child.gone = True
        console.line(f"[launcher] {death} at {sim_time:.2f} sim s: the run goes on without it ({why})")
        return None
    console.line(f"[launcher] {death} at {sim_time:.2f} sim s: stopping the run ({why})")
    return f"{death} ({why})"


def summary(scenario, progress, recording, wall: float, end_reason: str, crashes: list[str]) -> str:
    mission = progress.mission
    found, served = recording.found_by_victim, recording.served_by_victim
    victims = ", ".join(
        f"{v.id} "
        + (f"found {found[v.id]['t']:.1f} s" if v.id in found else "not found")
        + (f", served {served[v.id]['t']:.1f} s" if v.id in served else "")
        for v in scenario.victims
    )
    lines = [
        f"[launcher] summary: {end_reason or 'stopped'}; {progress.sim_time:.2f} sim s in {wall:.1f} wall s "
        f"(real-time factor {progress.real_time_factor():.2f}x)",
        f"[launcher]   victims: {len(found)}/{len(scenario.victims)} found, {len(served)} served ({victims})",
        f"[launcher]   falls {recording.falls}, lockstep misses {recording.lockstep_misses}",
    ]
    if not scenario.links.nominal:
        lines.append(
            f"[launcher]   links: {recording.best_effort['dropped']} of {recording.best_effort['sent']} best-effort "
            f"messages lost (drop {scenario.links.drop:g}), the rest {scenario.links.delay:g} s late"
        )
    lines += [
        f"[launcher]   {node} rejected {n} message(s) on {topic} (its log says why)"
        for node, counts in sorted(recording.rejected_inputs.items())
        for topic, n in sorted(counts.items())
    ]
    lines += [f"[launcher]   crash: {line}" for line in crashes]
    if mission is not None:
        lines.append(
            f"[launcher]   area seen {100 * mission.coverage:.1f}%; tasks: {mission.tasks_done} done, "
            f"{mission.tasks_active} active, {mission.tasks_pending} pending"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
