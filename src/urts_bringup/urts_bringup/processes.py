"""Child-process supervision: start, prefix output, start again (a respawn), stop in escalating steps, never orphan.

Each child gets its own process group (so the launcher decides the order of
shutdown and a terminal Ctrl-C does not race it) and PR_SET_PDEATHSIG, so the
kernel kills it even if the launcher itself is SIGKILLed.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from urts_bringup.crash_policy import SHUTDOWN, CrashPolicy

_PR_SET_PDEATHSIG = 1
#: (signal, seconds to wait for exit after sending it)
STOP_STEPS = ((signal.SIGINT, 2.0), (signal.SIGTERM, 1.5), (signal.SIGKILL, 1.0))
#: The same for the children stopped last (the recorder finishing its file): a loaded run's recorder took
#: more than 3.5 s to exit after SIGINT and was killed.
LAST_STOP_STEPS = ((signal.SIGINT, 10.0), (signal.SIGTERM, 1.5), (signal.SIGKILL, 1.0))
#: Wall seconds a respawn waits for the dead child's last output lines (its pipe closes as it dies).
RESPAWN_OUTPUT_WAIT_S = 0.5


def _die_with_parent() -> None:
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _child_setup(niceness: int) -> Callable[[], None]:
    def setup() -> None:
        _die_with_parent()
        if niceness:
            os.nice(niceness)

    return setup


@dataclass
class Child:
    label: str
    argv: list[str]
    policy: CrashPolicy
    niceness: int = 0
    #: The child's environment, when not the supervisor's.
    env: dict[str, str] | None = None
    #: The agent whose lockstep periods wait for a node of this child (its controller or motion planner), if any.
    lockstep_agent: str | None = None
    proc: subprocess.Popen | None = None
    reader: threading.Thread | None = None
    respawns: int = 0
    #: Exited, and the run goes on without it (policy continue).
    gone: bool = False

    @property
    def pid(self) -> int:
        return self.proc.pid if self.proc else -1

    def poll(self) -> int | None:
        return self.proc.poll() if self.proc else None


class Supervisor:
    """Owns every child; ``emit`` prints one line (the launcher keeps its progress line tidy)."""

    def __init__(self, env: dict, emit: Callable[[str], None]):
        self.env = env
        self.emit = emit
        self.children: list[Child] = []

    def start(
        self,
        label: str,
        argv: list[str],
        policy: CrashPolicy = CrashPolicy(SHUTDOWN),
        niceness: int = 0,
        env: dict[str, str] | None = None,
        lockstep_agent: str | None = None,
    ) -> Child:
        """Start a child; ``niceness`` is added to its nice value (a lower CPU priority), ``policy`` says what the
        launcher does when it dies (urts_bringup.crash_policy), ``env`` replaces the supervisor's environment,
        ``lockstep_agent`` is the agent whose lockstep waits for one of its nodes."""
        child = Child(label=label, argv=argv, policy=policy, niceness=niceness, env=env, lockstep_agent=lockstep_agent)
        self._spawn(child)
        self.children.append(child)
        return child

    def respawn(self, child: Child) -> None:
        """Start ``child`` again, with the same arguments and niceness, once the dead one's last lines are out."""
        child.reader.join(timeout=RESPAWN_OUTPUT_WAIT_S)
        child.respawns += 1
        self._spawn(child)

    def _spawn(self, child: Child) -> None:
        child.proc = subprocess.Popen(
            child.argv,
            env=child.env or self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=_child_setup(child.niceness),
            bufsize=1,
            text=True,
            errors="replace",
        )
        child.reader = threading.Thread(target=self._pump, args=(child.label, child.proc), daemon=True)
        child.reader.start()

    def _pump(self, label: str, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            line = line.rstrip("\n")
            if _is_noise(line):
                continue
            self.emit(f"[{label}] {line}")

    def exited(self) -> list[Child]:
        """The children that have exited and are neither respawned nor gone yet."""
        return [child for child in self.children if not child.gone and child.poll() is not None]

    def stop_all(self, last: Sequence[str] = ()) -> list[str]:
        """SIGINT, then SIGTERM, then SIGKILL each child's process group; return what each step did. The
        children labelled in ``last`` are stopped once the others are gone (a recorder then sees the end)."""
        report = []
        report += _stop([c for c in self.children if c.label not in last], STOP_STEPS)
        report += _stop([c for c in self.children if c.label in last], LAST_STOP_STEPS)
        for c in self.children:
            # Reap and also clean any grandchild left in the group.
            _signal_group(c, signal.SIGKILL)
            if c.proc:
                c.proc.wait(timeout=5)
            if c.reader:
                c.reader.join(timeout=1)
        return report


def _stop(children: list[Child], steps) -> list[str]:
    """The escalation of ``steps`` (signal, grace s) on ``children``; what each step after SIGINT was sent to."""
    report = []
    for sig, grace in steps:
        alive = [c for c in children if c.poll() is None]
        if not alive:
            break
        for c in alive:
            _signal_group(c, sig)
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(c.poll() is None for c in alive):
            time.sleep(0.05)
        if sig != signal.SIGINT:
            report.append(f"{signal.Signals(sig).name} sent to " + ", ".join(c.label for c in alive))
    return report


def _signal_group(child: Child, sig: int) -> None:
    try:
        os.killpg(child.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _is_noise(line: str) -> bool:
    """nanobind's leak report at interpreter exit is noise for users (see shared notes)."""
    return line.startswith("nanobind: leaked") or line.startswith(" - leaked") or "nanobind" in line and "leak" in line


def exit_description(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


def python_argv(module: str, args: list[str], function: str = "main") -> list[str]:
    """Run ``module.function()``, which reads ``args`` from sys.argv, in a fresh interpreter (works from src/ and
    from a colcon install).

    Until ``run_node`` hands SIGINT to rclpy, a SIGINT ends the process at once: it is still importing, with
    nothing to clean up. Raised there as KeyboardInterrupt, it surfaced as tracebacks from importlib's
    callbacks or as "ImportError: initialization failed" of a C extension (scipy), and blocking it instead
    held every stop during the start-up's imports to the SIGTERM that follows 2 s later."""
    program = "; ".join(
        [
            "import os, signal",
            "signal.signal(signal.SIGINT, lambda *_: os._exit(0))",
            "import sys",
            f"from {module} import {function}",
            f"sys.exit({function}())",
        ]
    )
    return [sys.executable, "-c", program, *args]
