"""Issue 13, item 7: SIGINT and SIGTERM at random moments of a run stop every child within 5 s, with no traceback,
no orphan and a readable recording, every time (the children's stop as the launcher times it, from the signal's
arrival to the last exit; the launcher itself exits once it has written the run's files)."""

import json
import random
import signal
import subprocess
import time

import pytest
from support import (
    SHORT_SCENARIO,
    assert_stopped_in_time,
    check_recording_readable,
    child_pids,
    launcher_cmd,
    pid_alive,
    signal_and_wait,
)

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

RUNS = 10
#: Wall seconds after the start at which a run is stopped: from the nodes starting up to the mission running.
STOP_AFTER = (1.0, 14.0)


def stop_plan(seed: int = 13):
    """(signal, wall seconds after start) of each run: both signals, at moments drawn once (reproducible)."""
    rng = random.Random(seed)
    return [(signal.SIGINT if k % 2 == 0 else signal.SIGTERM, round(rng.uniform(*STOP_AFTER), 2)) for k in range(RUNS)]


@pytest.mark.parametrize("run", range(RUNS))
def test_a_signal_at_a_random_moment_stops_everything_cleanly(ros_env, tmp_path, run):
    sig, after = stop_plan()[run]
    out_dir = tmp_path / "run"
    launcher = subprocess.Popen(
        launcher_cmd(SHORT_SCENARIO, "--out", str(out_dir)),
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    time.sleep(after)
    out, stopped_in = signal_and_wait(launcher, sig)
    label = f"{sig.name} after {after} s"
    (tmp_path / "launcher.log").write_text(out)
    print(f"{label}: exit {launcher.returncode}, stopped in {stopped_in:.2f} s")
    assert launcher.returncode == 128 + sig, f"{label}: exit {launcher.returncode}\n{out[-3000:]}"
    assert_stopped_in_time(out, stopped_in, label)
    assert "Traceback" not in out, f"{label}:\n{out[-5000:]}"
    assert "SIGKILL sent" not in out, f"{label}: a child needed SIGKILL\n{out[-3000:]}"
    pids = child_pids(out)
    assert pids and not [p for p in pids if pid_alive(p)], f"{label}: orphan child processes"
    sim_time = json.loads((out_dir / "summary.json").read_text())["sim_time_s"]
    check_recording_readable(out_dir / "run.mcap", label, expect_messages=sim_time > 0)
