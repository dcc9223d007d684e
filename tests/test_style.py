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
