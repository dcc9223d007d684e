"""Issue 12, item 4: a mission spread over two hosts. bench/mission/two_hosts.py runs the ground (sim bridge,
ground station, viewer, recorder) and the team (every agent's nodes) in two network namespaces joined by a veth
pair, Fast DDS on UDP only: the lockstep's measurements and commands cross the veth every period. Root only."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support import ROOT, free_domain_id

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

BENCH = ROOT / "bench" / "mission" / "two_hosts.py"


def network_namespaces_available() -> bool:
    if os.geteuid() != 0 or shutil.which("ip") is None:
        return False
    probe = f"urts_probe_{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True).returncode == 0
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return made


@pytest.mark.skipif(not network_namespaces_available(), reason="needs root and ip netns")
def test_the_ground_and_the_team_on_two_hosts_run_the_lockstep_over_the_network(tmp_path: Path):
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, str(BENCH), "--duration", "8", "--domain-id", str(free_domain_id()), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sim_time_s"] >= 8.0 and summary["lockstep_misses"] == 0 and summary["falls"] == 0, summary
    crossed = re.search(r"ground -> team ([\d.]+) MB, team -> ground ([\d.]+) MB", done.stdout)
    assert crossed, done.stdout
    # every period's measurements went out and every period's commands came back over the veth
    assert min(float(crossed.group(1)), float(crossed.group(2))) > 1.0, done.stdout
