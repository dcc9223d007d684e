"""``./urts report RUN_DIR``: ``report.html`` (self-contained, figures inline) and ``summary.json`` from a run.

Reads ``RUN_DIR/run.mcap`` (the run's recording: the message types come from
the file's schemas, the bytes are decoded by rclpy's deserializer) and the
scenario the run used (``report.json``'s ``scenario_file``, else
``RUN_DIR/scenario.yaml``, else the default). The launcher runs it at the end
of each recorded run. The report shows (issue 11, item 4): the map with the
area seen, tracks, footsteps, victims and their detection and serve times;
per agent the reference against the actual motion and the tracking error;
fault estimates against the injected truth; each biped's measured ZMP
against its planned soles; a behaviour timeline per agent; the task
allocation events; the real-time factor over time.
"""

from __future__ import annotations

import argparse
import base64
import html
import io
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from urts_bringup.ground_truth import estimate_channel, estimate_series, fault_estimation, true_uav_errors
from urts_bringup.run_report import Recording, RunOutcome, plot_mission, stamp_seconds, summary_dict
from urts_common import topics
from urts_common.robots import BIPED_JOINT_NAMES
from urts_common.scenario import ScenarioError, default_scenario_path, load_scenario
from urts_common.signals import sample
from urts_planning.core.tasks import TaskState, TaskType

EXIT_BAD_INPUT = 2
#: sim s after which tracking errors count as settled (a biped's stand-up and a UAV's first answer start far off)
SETTLED_AFTER_S = 2.0
#: the joint whose reference and measurement the report plots per biped
SHOWN_JOINT = "l_knee"


def read_recording(path: Path, wanted) -> dict[str, list[object]]:
    """topic -> its messages in order, for the topics ``wanted(topic)`` accepts."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from urts_bringup.recorder_node import message_class

    out: dict[str, list[object]] = defaultdict(list)
    classes = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(topics=None):
            if not wanted(channel.topic):
                continue
            if schema.name not in classes:
                classes[schema.name] = message_class(schema.name)
            out[channel.topic].append(deserialize_message(message.data, classes[schema.name]))
    return out


def _wanted(topic: str) -> bool:
    leaf = topic.rsplit("/", 1)[-1]
    return topic in (topics.DETECTIONS, topics.TASKS, topics.COVERAGE, topics.DIAGNOSTICS, topics.MISSION) or leaf in (
        topics.ODOM,
        topics.BEHAVIOR,
        topics.CONTROLLER_STATUS,
        topics.FAULT_ESTIMATE,
        topics.CONTACT,
        topics.FOOTSTEPS,
        topics.REFERENCE,
        topics.MEASUREMENT,
    )


def recording_from(messages: dict[str, list[object]], agents) -> Recording:
    """The run report's Recording, replayed from the recorded messages as the launcher's monitor takes them."""
    recording = Recording()
    for msg in messages.get(topics.DETECTIONS, []):
        recording.on_detections(msg)
    for msg in messages.get(topics.TASKS, []):
        recording.on_tasks(msg)
    for msg in messages.get(topics.MISSION, []):
        recording.on_mission(msg)
    for msg in messages.get(topics.COVERAGE, [])[-1:]:
        recording.on_coverage(msg)
    for msg in messages.get(topics.DIAGNOSTICS, []):
        recording.on_diagnostics(msg)
    for ns in agents:
        for msg in messages.get(f"{ns}/{topics.ODOM}", []):
            recording.on_odom(ns, msg)
        for msg in messages.get(f"{ns}/{topics.BEHAVIOR}", []):
            recording.on_behavior(ns, msg)
    return recording


# ----------------------------------------------------------------- figures


def _png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode()


def map_figure(scenario, recording, messages) -> str:
    buffer = io.BytesIO()
    plot_mission(
        scenario,
        recording,
        buffer,
        footsteps={
            ns: _planned_soles(messages, ns) for ns in (a.namespace for a in scenario.agents() if a.kind == "biped")
        },
    )
    return base64.b64encode(buffer.getvalue()).decode()


def _planned_soles(messages, ns) -> np.ndarray:
    """Every sole position the biped's walks planned, (N, 2)."""
    from urts_common import conversions as cv

    paths = [p[:, :2] for p in cv.readable(cv.path_to_array, messages.get(f"{ns}/{topics.FOOTSTEPS}", [])) if len(p)]
    return np.vstack(paths) if paths else np.zeros((0, 2))


def tracking_errors(scenario, messages) -> dict:
    """Each agent's tracking error |e| as its controller reports it (controller_status): max and RMS over the run,
    and the max after its first 2 sim s (a biped's stand-up and a UAV's first answer start far off); for a UAV
    also its true position error (ground_truth.true_uav_errors: a sensor attack fools the first, not this)."""
    out = {}
    for agent in scenario.agents():
        status = [
            (stamp_seconds(m), m.tracking_error)
            for m in messages.get(f"{agent.namespace}/{topics.CONTROLLER_STATUS}", [])
        ]
        errors = np.array([e for _, e in status if math.isfinite(e)])
        settled = [e for t, e in status if t >= SETTLED_AFTER_S and math.isfinite(e)]
        if len(errors):
            out[agent.namespace] = {
                "max": round(float(errors.max()), 4),
                "rms": round(float(np.sqrt(np.mean(errors**2))), 4),
                "max_after_2s": round(float(max(settled)), 4) if settled else None,
                "samples": len(errors),
            }
            if agent.kind == "uav":
                true = true_uav_errors(agent.namespace, messages, SETTLED_AFTER_S)[:, 1]
                if len(true):
                    out[agent.namespace] |= {
                        "true_position_max_after_2s": round(float(true.max()), 4),
                        "true_position_rms_after_2s": round(float(np.sqrt(np.mean(true**2))), 4),
                    }
    return out


def tracking_figure(scenario, messages) -> str:
    import matplotlib.pyplot as plt

    from urts_common import conversions as cv

    agents = scenario.agents()
    fig, axes = plt.subplots(len(agents), 2, figsize=(11, 2.6 * len(agents)), squeeze=False)
    for row, agent in zip(axes, agents):
        ns = agent.namespace
        left, right = row
        if agent.kind == "uav":
            odom = [(o[0], *o[1]) for o in cv.readable(cv.odometry_to_arrays, messages.get(f"{ns}/{topics.ODOM}", []))]
            refs = [
                r[:2] for r in cv.readable(cv.uav_trajectory_to_arrays, messages.get(f"{ns}/{topics.REFERENCE}", []))
            ]
            if odom:
                odom = np.array(odom)
                for k, axis in enumerate("xyz"):
                    left.plot(odom[:, 0], odom[:, 1 + k], label=f"{axis} actual")
            for k, (times, position) in enumerate(refs):
                for j, axis in enumerate("xyz"):
                    left.plot(times, position[:, j], "k--", linewidth=0.6, label="reference" if k == j == 0 else None)
            left.set_ylabel("m")
        else:
            j = BIPED_JOINT_NAMES.index(SHOWN_JOINT)
            measured = [
                (t, q[j])
                for t, q, *_ in cv.readable(
                    lambda m: cv.joint_state_to_arrays(m, BIPED_JOINT_NAMES, finite=False),
                    messages.get(f"{ns}/{topics.MEASUREMENT}", []),
                )
            ]
            refs = [
                r[:2]
                for r in cv.readable(
                    lambda m: cv.joint_trajectory_to_arrays(m, BIPED_JOINT_NAMES),
                    messages.get(f"{ns}/{topics.REFERENCE}", []),
                )
            ]
            if measured:
                measured = np.array(measured)
                left.plot(measured[:, 0], measured[:, 1], label=f"{SHOWN_JOINT} measured")
            for k, (times, q) in enumerate(refs):
                left.plot(times, q[:, j], "k--", linewidth=0.6, label="reference" if k == 0 else None)
            left.set_ylabel("rad")
        left.set_title(f"{ns}: reference and actual", fontsize=9)
        _legend(left, loc="upper right")
        status = np.array(
            [(stamp_seconds(m), m.tracking_error) for m in messages.get(f"{ns}/{topics.CONTROLLER_STATUS}", [])]
        )
        if len(status):
            right.plot(status[:, 0], status[:, 1], color="tab:red")
        right.set_title(f"{ns}: tracking error |e| (controller's estimate)", fontsize=9)
        for ax in row:
            ax.grid(alpha=0.3)
            ax.set_xlabel("sim s")
    fig.tight_layout()
    return _png(fig)


def faults_figure(scenario, messages) -> str | None:
    import matplotlib.pyplot as plt

    faults = [f for f in scenario.faults if f.target in ("sensor", "actuator")]
    if not faults:
        return None
    fig, axes = plt.subplots(len(faults), 1, figsize=(11, 2.6 * len(faults)), squeeze=False)
    for ax, fault in zip(axes[:, 0], faults):
        estimates = messages.get(f"{fault.agent}/{topics.FAULT_ESTIMATE}", [])
        times = (
            np.array([stamp_seconds(m) for m in estimates]) if estimates else np.linspace(0.0, scenario.duration, 200)
        )
        for channel in fault.channels:
            name, estimated = estimate_channel(fault, channel)
            ax.plot(times, sample(fault.profile, times), "k--", label=f"{name}: injected")
            series = estimate_series(fault, estimated, estimates)
            if len(series):
                ax.plot(series[:, 0], series[:, 1], label=f"{estimated}: estimated")
        ax.set_title(f"{fault.agent}: {fault.target} fault, injected and estimated", fontsize=9)
        ax.set_xlabel("sim s")
        _legend(ax)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def zmp_figure(scenario, messages, robot) -> str | None:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    bipeds = [a.namespace for a in scenario.agents() if a.kind == "biped"]
    if not bipeds:
        return None
    fig, axes = plt.subplots(1, len(bipeds), figsize=(5.5 * len(bipeds), 5), squeeze=False)
    for ax, ns in zip(axes[0], bipeds):
        from urts_common.conversions import path_to_planar_poses

        plans = [m for m in messages.get(f"{ns}/{topics.FOOTSTEPS}", []) if m.poses]
        contact = [m for m in messages.get(f"{ns}/{topics.CONTACT}", []) if m.zmp_valid]
        for x, y, yaw in path_to_planar_poses(plans[0]) if plans else np.zeros((0, 3)):
            corner = np.array([x, y]) - _rotate(yaw, [robot.foot_length / 2, robot.foot_width / 2])
            ax.add_patch(
                Rectangle(
                    corner,
                    robot.foot_length,
                    robot.foot_width,
                    angle=np.degrees(yaw),
                    fill=False,
                    edgecolor="tab:orange",
                    linewidth=0.8,
                )
            )
        if plans and contact:
            first, last = stamp_seconds(plans[0]), stamp_seconds(plans[1]) if len(plans) > 1 else np.inf
            zmp = np.array([(m.zmp.x, m.zmp.y) for m in contact if first <= stamp_seconds(m) < last])
            if len(zmp):
                ax.plot(zmp[:, 0], zmp[:, 1], linewidth=0.6, color="tab:blue", label="measured ZMP")
        ax.set_aspect("equal")
        ax.set_title(f"{ns}: measured ZMP over the first walk's planned soles", fontsize=9)
        _legend(ax)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def _legend(ax, **kwargs) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, **kwargs)


def _rotate(yaw, v):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def gantt_figure(scenario, recording, end: float) -> str:
    import matplotlib.pyplot as plt

    agents = [a.namespace for a in scenario.agents()]
    names = sorted({name for ns in agents for _, name in recording.behaviors.get(ns, [])})
    colors = {name: plt.cm.tab20(k % 20) for k, name in enumerate(names)}
    fig, ax = plt.subplots(figsize=(11, 0.6 * len(agents) + 1.5))
    for row, ns in enumerate(agents):
        history = recording.behaviors.get(ns, [])
        for (t, name), (t_next, _) in zip(history, history[1:] + [(end, "")]):
            ax.broken_barh([(t, max(t_next - t, 1e-3))], (row - 0.4, 0.8), color=colors[name])
    ax.set_yticks(range(len(agents)), agents)
    ax.set_xlabel("sim s")
    ax.legend(
        handles=[plt.Rectangle((0, 0), 1, 1, color=c) for c in colors.values()],
        labels=list(colors),
        fontsize=7,
        ncol=6,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.25),
    )
    ax.set_title("behaviour per agent", fontsize=9)
    fig.tight_layout()
    return _png(fig)


def rtf_figure(messages) -> str | None:
    import matplotlib.pyplot as plt

    points = []
    for msg in messages.get(topics.DIAGNOSTICS, []):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "real_time_factor" in values:
                points.append((float(values["sim_time"]), float(values["real_time_factor"])))
    if not points:
        return None
    points = np.array(points)
    fig, ax = plt.subplots(figsize=(11, 2.5))
    ax.plot(points[:, 0], points[:, 1])
    ax.set_xlabel("sim s")
    ax.set_ylabel("real-time factor")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def task_events(messages) -> list[tuple]:
    """(t, task, type, state, agent) each time a task's state or agent changes."""
    last, events = {}, []
    for msg in messages.get(topics.TASKS, []):
        for task in msg.tasks:
            key = (task.state, task.agent)
            if last.get(task.id) != key:
                last[task.id] = key
                events.append(
                    (stamp_seconds(msg), task.id, TaskType(task.type).name, TaskState(task.state).name, task.agent)
                )
    return events


# -------------------------------------------------------------------- page


def render_html(scenario, summary: dict, figures: dict[str, str | None], events: list[tuple]) -> str:
    rows = "".join(
        f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(json.dumps(v))}</td></tr>"
        for k, v in summary.items()
        if k != "victims"
    )
    victims = "".join(
        f"<tr><td>{html.escape(v['id'])}</td><td>{v['found_s']}</td><td>{html.escape(str(v['found_by']))}</td>"
        f"<td>{v['served_s']}</td><td>{html.escape(str(v['served_by']))}</td></tr>"
        for v in summary["victims"]
    )
    images = "".join(
        f'<h2>{html.escape(title)}</h2><img alt="{html.escape(title)}" src="data:image/png;base64,{data}">'
        for title, data in figures.items()
        if data
    )
    table = "".join(
        f"<tr><td>{t:.2f}</td><td>{html.escape(i)}</td><td>{k}</td><td>{s}</td><td>{html.escape(a)}</td></tr>"
        for t, i, k, s, a in events
    )
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>URTS run: {html.escape(scenario.name)}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}img{{max-width:100%}}
table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}</style>
<script>
// for a headless browser's check: how many figures decoded (tests/test_report_browser.py)
window.addEventListener("load", () => {{
  const images = Array.from(document.images);
  document.body.dataset.imagesLoaded = images.filter(i => i.complete && i.naturalWidth > 0).length + "/" +
  images.length;
}});
</script>
</head><body>
<h1>URTS run: {html.escape(scenario.name)}</h1>
<table>{rows}</table>
<h2>Victims</h2><table><tr><th>victim</th><th>found (sim s)</th><th>by</th><th>served (sim s)</th><th>by</th></tr>
{victims}</table>
{images}
<h2>Task allocation events</h2>
<table><tr><th>sim s</th><th>task</th><th>type</th><th>state</th><th>agent</th></tr>{table}</table>
</body></html>
"""


def build_report(run_dir: Path, scenario, info: dict) -> list[Path]:
    """report.html and summary.json of the run in ``run_dir`` from its run.mcap; ``info``: exit_code,
    end_reason, wall_time_s and crashes as the launcher knew them (the recording has no wall time)."""
    from urts_common.robots import BipedParams

    messages = read_recording(run_dir / "run.mcap", _wanted)
    agents = [a.namespace for a in scenario.agents()]
    recording = recording_from(messages, agents)
    mission = messages.get(topics.MISSION, [None])[-1]
    sim_time = max((stamp_seconds(m) for m in messages.get(f"{agents[0]}/{topics.ODOM}", [])), default=0.0)
    summary = summary_dict(
        RunOutcome(
            scenario,
            recording,
            sim_time,
            info.get("wall_time_s", 0.0),
            info.get("exit_code", 0),
            mission,
            info.get("end_reason", ""),
            info.get("crashes", ()),
        )
    )
    summary["tracking_error"] = tracking_errors(scenario, messages)
    summary["fault_estimation"] = fault_estimation(scenario, messages)
    figures = {
        "Map: area seen, tracks, planned soles, victims": map_figure(scenario, recording, messages),
        "Reference and actual, tracking error": tracking_figure(scenario, messages),
        "Fault estimates and the injected truth": faults_figure(scenario, messages),
        "Biped ZMP and the support polygons": zmp_figure(scenario, messages, BipedParams()),
        "Behaviour timeline": gantt_figure(scenario, recording, sim_time),
        "Real-time factor": rtf_figure(messages),
    }
    summary_path, report_path = run_dir / "summary.json", run_dir / "report.html"
    summary_path.write_text(json.dumps(summary, indent=2))
    report_path.write_text(render_html(scenario, summary, figures, task_events(messages)))
    return [summary_path, report_path]


def run_scenario(run_dir: Path):
    """The scenario a run used: its report.json's scenario_file, else its scenario.yaml, else the default."""
    report = run_dir / "report.json"
    if report.exists():
        path = json.loads(report.read_text()).get("scenario_file")
        if path and Path(path).exists():
            return load_scenario(path), json.loads(report.read_text())
    copy = run_dir / "scenario.yaml"
    return load_scenario(str(copy) if copy.exists() else default_scenario_path()), {}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="urts report", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a run's output folder (with run.mcap)")
    args = parser.parse_args(argv)
    if not (args.run_dir / "run.mcap").is_file():
        print(
            f"urts report: {args.run_dir / 'run.mcap'}: no recording (was the run started with --no-record?)",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    try:
        scenario, info = run_scenario(args.run_dir)
    except ScenarioError as exc:
        print(f"urts report: the run's scenario is invalid:\n{exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for path in build_report(args.run_dir, scenario, info):
        print(f"urts report: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
