"""Helpers for the system tests (importable: pytest.ini puts tests/ on the path)."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "src" / "urts_bringup" / "scenarios" / "default.yaml"


def launcher_cmd(*args):
    return [sys.executable, "-m", "urts_bringup.launcher", *map(str, args)]


def run_launcher(*args, env=None, timeout=60):
    return subprocess.run(launcher_cmd(*args), env=env, capture_output=True, text=True, timeout=timeout)
