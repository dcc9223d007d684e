"""What a run leaves behind: ``summary.json``, ``report.json`` and ``mission.png`` in the run's output folder.

``summary.json`` holds the mission's figures (issue 11): whether it
completed and why it ended, coverage (the area seen), victims found and
served with their times, falls, lockstep misses, the agents lost and where
their tasks went when, real-time factor, sim and wall time. ``report.json``
adds each agent's details; ``mission.png`` draws the area seen, the tracks
and the victims.

ROS-free: it takes the scenario and what the launcher's monitor recorded
(plain lists), so it can be tested and re-plotted without DDS.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from urts_bringup.mission_end import GONE
from urts_common import topics
from urts_common.coverage_grid import SEEN
from urts_planning.core.tasks import TERMINAL_STATES, TaskState, TaskType

#: Odometry is kept every this many sim seconds per agent: enough for a plot of a 20 m area.
TRACK_PERIOD = 0.1


#: The behaviour a biped reports once it has fallen (urts_behavior Behavior.FALLEN)
FALLEN = "FALLEN"


def stamp_seconds(msg) -> float:
    """A message's header stamp in float seconds (any message class with ``header``)."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@dataclass
class Recording:
    """Per-agent tracks (t, x, y, z), behaviour changes (t, name), detections, victims served, the latest
    coverage grid, the sim's lockstep misses, and for the lost agents each task's holders (t, agent, state)
    and each agent's health (t, name) as the ground station published them, every change once."""

    tracks: dict[str, list[tuple[float, float, float, float]]] = field(default_factory=dict)
    behaviors: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    detections: list[dict] = field(default_factory=list)
    served: list[dict] = field(default_factory=list)
    #: (values (height, width) int8 as on /coverage, resolution m, origin (x, y)) or None
    coverage: tuple[object, float, tuple[float, float]] | None = None
    lockstep_misses: int = 0
    #: The sim's best-effort messages sent and lost to the scenario's links (urts_sim_bridge.core.links).
    best_effort: dict[str, int] = field(default_factory=lambda: {"sent": 0, "dropped": 0})
    #: node -> {topic: messages it rejected} (urts_common.rejections)
    rejected_inputs: dict[str, dict[str, int]] = field(default_factory=dict)
    task_holders: dict[str, list[tuple[float, str, int]]] = field(default_factory=dict)
    task_types: dict[str, int] = field(default_factory=dict)
    health: dict[str, list[tuple[float, str]]] = field(default_factory=dict)

    def add_odom(self, agent: str, t: float, position) -> None:
        track = self.tracks.setdefault(agent, [])
        if not track or t - track[-1][0] >= TRACK_PERIOD - 1e-9:  # stamps are floats: 0.3 - 0.2 < 0.1
            track.append((t, float(position[0]), float(position[1]), float(position[2])))

    def add_behavior(self, agent: str, t: float, name: str) -> None:
        history = self.behaviors.setdefault(agent, [])
        if not history or history[-1][1] != name:
            history.append((t, name))

    def add_detection(self, t: float, victim_id: str, agent: str, position) -> None:
        if all(d["victim"] != victim_id for d in self.detections):
            self.detections.append(
                {"t": t, "victim": victim_id, "agent": agent, "position": [float(v) for v in position]}
            )

    # The messages as the launcher's monitor takes them live and the report replays them from run.mcap
    # (rclpy's message classes; only their fields are read).

    def on_odom(self, agent: str, msg) -> None:
        p = msg.pose.pose.position
        self.add_odom(agent, stamp_seconds(msg), (p.x, p.y, p.z))

    def on_behavior(self, agent: str, msg) -> None:
        self.add_behavior(agent, stamp_seconds(msg), msg.name)

    def on_detections(self, msg) -> None:
        for d in msg.detections:  # stamped t_k by the sim
            self.add_detection(stamp_seconds(msg), d.victim_id, d.agent, (d.position.x, d.position.y, d.position.z))

    def on_tasks(self, msg) -> None:
        t = stamp_seconds(msg)
        for task in msg.tasks:
            if task.type == TaskType.RESCUE and task.state == TaskState.DONE:
                self.add_served(t, task.victim_id, task.agent)
            holders = self.task_holders.setdefault(task.id, [])
            if not holders or holders[-1][1:] != (task.agent, task.state):
                holders.append((t, task.agent, task.state))
            self.task_types[task.id] = task.type

    def on_mission(self, msg) -> None:
        t = stamp_seconds(msg)
        for agent, health in zip(msg.agents, msg.agent_health):
            history = self.health.setdefault(agent, [])
            if not history or history[-1][1] != health:
                history.append((t, health))

    def on_coverage(self, msg) -> None:
        values = np.array(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)
        self.coverage = (values, msg.info.resolution, (msg.info.origin.position.x, msg.info.origin.position.y))

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            node, _, what = status.name.rpartition(": ")
            if what == topics.REJECTED_INPUT_STATUS:
                self.rejected_inputs[node] = {
                    kv.key.removeprefix(topics.REJECTED_COUNT_KEY): int(kv.value) for kv in status.values
                }
            for kv in status.values:
                if kv.key == "missed_steps":
                    self.lockstep_misses = int(kv.value)
                elif kv.key in ("best_effort_sent", "best_effort_dropped"):
                    self.best_effort[kv.key.removeprefix("best_effort_")] = int(kv.value)

    def add_served(self, t: float, victim_id: str, agent: str) -> None:
        if all(d["victim"] != victim_id for d in self.served):
            self.served.append({"t": t, "victim": victim_id, "agent": agent})

    @property
    def found_by_victim(self) -> dict[str, dict]:
        """victim id -> its detection (t, agent, position)."""
        return {d["victim"]: d for d in self.detections}

    @property
    def served_by_victim(self) -> dict[str, dict]:
        """victim id -> its service (t, agent)."""
        return {d["victim"]: d for d in self.served}

    def lost_agents(self) -> list[dict]:
        """Each agent the ground station called lost or failed: when, and where the tasks it held went when.

        Its tasks are the open ones it held until the last moment, at or before it was called lost, when it was
        left holding none: the ground station takes them all at once, when it is called lost, or before that when
        it fell or fell silent."""
        out = []
        for agent, history in self.health.items():
            lost = next(((t, health) for t, health in history if health in GONE), None)
            if lost is None:
                continue
            held = []  # (task id, from, until, index of the holder entry that ended it) of its open holdings
            for task_id, holders in self.task_holders.items():
                for i, (t, holder, state) in enumerate(holders):
                    if holder == agent and state not in TERMINAL_STATES:
                        until = holders[i + 1][0] if i + 1 < len(holders) else math.inf
                        held.append((task_id, t, until, i + 1))
            ends = sorted({until for _, _, until, _ in held if until <= lost[0]}, reverse=True)
            released = next((r for r in ends if not any(start <= r < until for _, start, until, _ in held)), None)
            tasks = []
            for task_id, _, until, after in held:
                if until != (released if released is not None else math.inf):
                    continue
                later = self.task_holders[task_id][after:]
                if later and later[0][2] in TERMINAL_STATES:
                    continue  # finished by the agent itself, not handed over
                taker = next(
                    (
                        (t, holder)
                        for t, holder, state in later
                        if holder not in ("", agent) and state not in TERMINAL_STATES
                    ),
                    None,
                )
                tasks.append(
                    {
                        "id": task_id,
                        "type": TaskType(self.task_types[task_id]).name,
                        "reassigned_s": round(taker[0], 3) if taker else None,
                        "to": taker[1] if taker else None,
                    }
                )
            out.append(
                {
                    "agent": agent,
                    "health": lost[1],
                    "lost_s": round(lost[0], 3),
                    "released_s": round(released, 3) if released is not None else None,
                    "tasks": tasks,
                }
            )
        return out

    @property
    def falls(self) -> int:
        """Times any agent entered FALLEN."""
        return sum(name == FALLEN for history in self.behaviors.values() for _, name in history)


def _finite_or_none(values):
    """JSON has no NaN: a diverged simulation shows as null, not as invalid JSON."""
    values = [float(v) for v in values]
    return values if all(math.isfinite(v) for v in values) else None


@dataclass(frozen=True)
class RunOutcome:
    """What a run's reports are made of.

    ``mission`` is the last /mission (MissionStatus) or None, ``end_reason`` why the run ended, ``crashes`` the
    launcher's line for each child that died during the run and what it did about it."""

    scenario: object
    recording: Recording
    sim_time: float
    wall: float
    exit_code: int
    mission: object | None = None
    end_reason: str = ""
    crashes: Sequence[str] = ()

    def timing(self) -> dict:
        """Sim and wall time of the run and their ratio, as both JSON files give them."""
        return {
            "sim_time_s": round(self.sim_time, 3),
            "wall_time_s": round(self.wall, 3),
            "real_time_factor": round(self.sim_time / self.wall, 4) if self.wall > 0 else 0.0,
        }


def report_dict(run: RunOutcome) -> dict:
    """The run, agent by agent (``report.json``)."""
    scenario, recording, mission = run.scenario, run.recording, run.mission
    agents = {}
    for spec in scenario.agents():
        track = recording.tracks.get(spec.namespace, [])
        path_length = sum(
            ((b[1] - a[1]) ** 2 + (b[2] - a[2]) ** 2 + (b[3] - a[3]) ** 2) ** 0.5 for a, b in zip(track, track[1:])
        )
        history = recording.behaviors.get(spec.namespace, [])
        agents[spec.namespace] = {
            "type": spec.kind,
            "spawn": list(spec.spawn),
            "final_position": _finite_or_none(track[-1][1:]) if track else None,
            "distance_travelled_m": round(path_length, 3) if math.isfinite(path_length) else None,
            "behaviors": [{"t": round(t, 3), "behavior": name} for t, name in history],
            "final_behavior": history[-1][1] if history else None,
        }
    report = {
        "scenario": scenario.name,
        "scenario_file": scenario.path,
        "exit_code": run.exit_code,
        "crashes": list(run.crashes),  # ./urts report puts them in summary.json again
        **run.timing(),
        "victims_total": len(scenario.victims),
        "victims_found": len(recording.detections),
        "detections": recording.detections,
        "agents": agents,
    }
    if mission is not None:
        report["mission"] = {
            "tasks_done": mission.tasks_done,
            "tasks_active": mission.tasks_active,
            "tasks_pending": mission.tasks_pending,
            "coverage": mission.coverage,
        }
    return report


def summary_dict(run: RunOutcome) -> dict:
    """The mission's figures (``summary.json``)."""
    scenario, recording, mission = run.scenario, run.recording, run.mission
    found, served = recording.found_by_victim, recording.served_by_victim
    victims = [
        {
            "id": v.id,
            "position": list(v.position),
            "found_s": round(found[v.id]["t"], 3) if v.id in found else None,
            "found_by": found[v.id]["agent"] if v.id in found else None,
            "served_s": round(served[v.id]["t"], 3) if v.id in served else None,
            "served_by": served[v.id]["agent"] if v.id in served else None,
        }
        for v in scenario.victims
    ]
    return {
        "scenario": scenario.name,
        "complete": bool(mission is not None and mission.complete),
        "end_reason": run.end_reason,
        "exit_code": run.exit_code,
        "coverage": round(float(mission.coverage), 4) if mission is not None else 0.0,
        "victims_total": len(scenario.victims),
        "victims_found": len(found),
        "victims_served": len(served),
        "victims": victims,
        "falls": recording.falls,
        "lockstep_misses": recording.lockstep_misses,
        "rejected_inputs": recording.rejected_inputs,
        "links": {"drop": scenario.links.drop, "delay_s": scenario.links.delay, **recording.best_effort},
        "lost_agents": recording.lost_agents(),
        "crashes": list(run.crashes),
        **run.timing(),
    }


def plot_mission(scenario, recording: Recording, path, footsteps=None) -> None:
    """Top view of the area: the area seen, obstacles, victims (found, served), every agent's track, detections
    and, given ``footsteps`` (namespace -> (N, 2) sole positions), each biped's planned soles. ``path``: a file
    name or a binary stream (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    ax.set_xlim(0.0, scenario.area.size_x)
    ax.set_ylim(0.0, scenario.area.size_y)
    ax.set_aspect("equal")
    if recording.coverage is not None:
        values, resolution, origin = recording.coverage
        seen = np.ma.masked_where(np.asarray(values) != SEEN, np.ones(np.shape(values)))
        height, width = np.shape(values)
        ax.imshow(
            seen,
            origin="lower",
            cmap="Greens",
            vmin=0.0,
            vmax=4.0,
            interpolation="nearest",
            extent=(origin[0], origin[0] + width * resolution, origin[1], origin[1] + height * resolution),
        )
    for obstacle in scenario.obstacles:
        ax.add_patch(Polygon(obstacle.footprint(), closed=True, color="0.45"))
    found, served = recording.found_by_victim, recording.served_by_victim
    for victim in scenario.victims:
        hit = victim.id in found
        ax.plot(
            *victim.position,
            marker="*",
            markersize=16,
            color="tab:green" if hit else "tab:red",
            markeredgecolor="k",
            linestyle="none",
        )
        label = f"found {found[victim.id]['t']:.0f} s" if hit else "not found"
        if victim.id in served:
            label += f", served {served[victim.id]['t']:.0f} s"
        ax.annotate(f"{victim.id} ({label})", victim.position, textcoords="offset points", xytext=(8, 6), fontsize=8)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, spec in enumerate(scenario.agents()):
        color = colors[k % len(colors)]
        ax.plot(spec.spawn[0], spec.spawn[1], marker="o", color=color, markeredgecolor="k", linestyle="none")
        track = recording.tracks.get(spec.namespace, [])
        history = recording.behaviors.get(spec.namespace, [])
        last = f", ends {history[-1][1]}" if history else ""
        if track:
            xs, ys = [p[1] for p in track], [p[2] for p in track]
            ax.plot(xs, ys, color=color, linewidth=1.5, label=f"{spec.namespace}{last}")
            ax.plot(xs[-1], ys[-1], marker="s", color=color, markeredgecolor="k", linestyle="none")
        else:
            ax.plot([], [], color=color, label=f"{spec.namespace} (no odometry){last}")
    for k, spec in enumerate(scenario.agents()):
        soles = (footsteps or {}).get(spec.namespace)
        if soles is not None and len(soles):
            ax.plot(soles[:, 0], soles[:, 1], ".", markersize=1.5, color=colors[k % len(colors)], alpha=0.5)
    for d in recording.detections:
        ax.plot(d["position"][0], d["position"][1], marker="x", markersize=12, color="k", linestyle="none")
    ax.set_xlabel("x (m, map frame)")
    ax.set_ylabel("y (m, map frame)")
    ax.set_title(
        f"{scenario.name}: area seen (green), tracks (o spawn, s end), victims (* green found), detections (x)",
        fontsize=9,
    )
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def write_report(out_dir: Path, run: RunOutcome) -> list[Path]:
    """summary.json, report.json and mission.png of ``run`` in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    summary_path = out_dir / "summary.json"
    summary_path.write_text(json.dumps(summary_dict(run), indent=2))
    report_path = out_dir / "report.json"
    report_path.write_text(json.dumps(report_dict(run), indent=2))
    plot_path = out_dir / "mission.png"
    plot_mission(run.scenario, run.recording, plot_path)
    return [summary_path, report_path, plot_path]
