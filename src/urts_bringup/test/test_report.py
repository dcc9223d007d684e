"""./urts report (issue 11, item 4) on a small synthetic recording, without DDS: summary.json from the recorded
messages, and a self-contained report.html with every figure inline."""

import base64
import json
import re

import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from support import DEFAULT_SCENARIO  # noqa: E402

from urts_bringup.recording import McapRecording  # noqa: E402
from urts_bringup.report import build_report, main  # noqa: E402
from urts_common import conversions as cv  # noqa: E402
from urts_common.scenario import load_scenario  # noqa: E402
from urts_interfaces.msg import (  # noqa: E402
    BehaviorState,
    ControllerStatus,
    MissionStatus,
    TargetDetection,
    TargetDetectionArray,
    Task,
    TaskArray,
)

UAV, BIPED = "/team_1/uav", "/team_1/biped_2"


def write_run(run_dir, scenario):
    """10 sim s: the UAV climbs, biped_2 walks, victim_1 is found at 2 s and served at 8 s."""
    recording = McapRecording(open(run_dir / "run.mcap", "wb"))
    streams = {}

    def put(topic, msg, t):
        if topic not in streams:
            streams[topic] = f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"
            recording.add_topic(topic, streams[topic])
        recording.write(topic, serialize_message(msg), int(t * 1e9))

    victim = scenario.victims[0]
    for k in range(101):
        t = 0.1 * k
        for ns, position in ((UAV, (2.0, 2.0, 0.5 * t)), (BIPED, (3.0 + 0.02 * k, 1.5, 0.3))):
            put(f"{ns}/odom", cv.make_odometry(t, position, (0, 0, 0, 1), (0, 0, 0), (0, 0, 0)), t)
            put(
                f"{ns}/controller_status",
                ControllerStatus(header=cv.make_header(t), mode="ftc", tracking_error=0.01),
                t,
            )
        put(
            "/diagnostics",
            DiagnosticArray(
                header=cv.make_header(t),
                status=[
                    DiagnosticStatus(
                        values=[
                            KeyValue(key="sim_time", value=f"{t:.3f}"),
                            KeyValue(key="real_time_factor", value="0.3"),
                            KeyValue(key="missed_steps", value="0"),
                        ]
                    )
                ],
            ),
            t,
        )
    for t, name in ((0.0, "STANDING"), (1.0, "WALKING"), (7.0, "PUT_SUPPLIES"), (9.0, "STANDING")):
        put(f"{BIPED}/behavior", BehaviorState(header=cv.make_header(t), name=name), t)
    put(
        "/detections",
        TargetDetectionArray(
            header=cv.make_header(2.0),
            detections=[
                TargetDetection(victim_id=victim.id, agent=UAV, position=cv.make_point([*victim.position, 0.0]))
            ],
        ),
        2.0,
    )
    for t, state in ((2.5, Task.STATE_ACTIVE), (8.0, Task.STATE_DONE)):
        put(
            "/tasks",
            TaskArray(
                header=cv.make_header(t),
                tasks=[Task(id="rescue_1", type=Task.TYPE_RESCUE, state=state, agent=BIPED, victim_id=victim.id)],
            ),
            t,
        )
    put("/mission", MissionStatus(header=cv.make_header(10.0), coverage=0.42, complete=False), 10.0)
    recording.close()


def test_the_report_comes_from_the_recording_with_every_figure_inline(tmp_path):
    scenario = load_scenario(DEFAULT_SCENARIO)
    write_run(tmp_path, scenario)
    summary_path, report_path = build_report(
        tmp_path, scenario, {"exit_code": 3, "end_reason": "reached 10 sim s", "wall_time_s": 33.3}
    )
    summary = json.loads(summary_path.read_text())
    assert (summary["complete"], summary["coverage"], summary["exit_code"]) == (False, 0.42, 3)
    assert (summary["victims_found"], summary["victims_served"], summary["falls"]) == (1, 1, 0)
    assert summary["victims"][0]["found_s"] == 2.0 and summary["victims"][0]["served_s"] == 8.0
    assert summary["sim_time_s"] == 10.0 and summary["wall_time_s"] == 33.3
    page = report_path.read_text()
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) >= 5 and all(base64.b64decode(i).startswith(b"\x89PNG") for i in images)
    assert "http" not in page.split("<body>")[1]  # self-contained: nothing fetched
    assert "rescue_1" in page and "DONE" in page  # the task allocation events


def test_a_run_without_a_recording_is_refused_with_exit_2(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert "no recording" in capsys.readouterr().err


def test_the_report_renders_in_headless_chromium_with_every_figure_loaded(tmp_path):
    """Debian's Chromium (installed on first use by tools/setup_workspace.py --chromium) loads the page from
    disk; the page's own load handler counts the figures that decoded, and a screenshot is taken."""
    import subprocess
    import sys

    from support import ROOT

    chromium = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "setup_workspace.py"), "--chromium"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert chromium.returncode == 0, chromium.stdout + chromium.stderr
    browser = chromium.stdout.strip().splitlines()[-1]
    scenario = load_scenario(DEFAULT_SCENARIO)
    write_run(tmp_path, scenario)
    _, report_path = build_report(tmp_path, scenario, {"exit_code": 3, "wall_time_s": 33.3})
    figures = len(re.findall(r'src="data:image/png', report_path.read_text()))
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars"]
    url = report_path.resolve().as_uri()
    dom = subprocess.run([browser, *flags, "--dump-dom", url], capture_output=True, text=True, timeout=120)
    assert f'data-images-loaded="{figures}/{figures}"' in dom.stdout, dom.stderr[-2000:]
    screenshot = tmp_path / "report.png"
    subprocess.run(
        [browser, *flags, f"--screenshot={screenshot}", "--window-size=1100,2400", url],
        capture_output=True,
        timeout=120,
    )
    assert screenshot.read_bytes().startswith(b"\x89PNG") and screenshot.stat().st_size > 50_000
