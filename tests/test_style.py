"""Style kept by a tool (issue 15): ruff's lint and format checks over the repository, with ruff.toml's rules.

A failure prints what ruff found; ``./urts exec ruff check --fix . && ./urts exec ruff format .`` fixes most.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def ruff(*args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    return subprocess.run([exe, *args], cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("check", [("check", "."), ("format", "--check", ".")], ids=["lint", "format"])
def test_ruff_is_clean(check):
    result = ruff(*check)
    assert result.returncode == 0, result.stdout + result.stderr


#: Calls that start node processes or DDS graphs paced by wall time: a test file using one is a system test.
SYSTEM_CALLS = (
    "start_node(",
    "RosProbe(",
    "SimClockProbe(",
    "open_quiet_world(",
    "run_biped(",
    "launcher_cmd(",
    "run_mission(",
)


def test_every_test_that_starts_nodes_is_marked_system():
    """./urts test runs unmarked tests in parallel: a mission beside a unit test loses a core and its timing."""
    unmarked = []
    for path in sorted([*ROOT.glob("src/*/test/test_*.py"), *ROOT.glob("tests/test_*.py")]):
        text = path.read_text()
        if path.name != "test_style.py" and any(call in text for call in SYSTEM_CALLS):
            if "pytestmark = pytest.mark.system" not in text:
                unmarked.append(str(path.relative_to(ROOT)))
    assert not unmarked, f"start nodes or DDS without pytestmark = pytest.mark.system: {unmarked}"
