"""What the launcher does when one of its children dies during a run (issue 13, item 2).

Per node, one of:

* ``respawn:N`` -- start it again with the same arguments, at most N times in a run; past that, or when it
  refused its configuration (exit code 2: it would again), the run stops as with ``shutdown``.
* ``shutdown`` -- stop every other child and end the run (exit code 1).
* ``continue`` -- the run goes on without it.

The defaults (``DEFAULT_POLICIES``) respawn the nodes whose state the rest of the graph holds or can rebuild, and
stop the run for the ones whose state is the mission itself. ROS-free.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

RESPAWN, SHUTDOWN, CONTINUE = "respawn", "shutdown", "continue"
ACTIONS = (RESPAWN, SHUTDOWN, CONTINUE)
#: A node's exit code for "this configuration cannot work" (urts_common.node_main.EXIT_BAD_INPUT, which imports
#: rclpy): respawning it cannot help.
EXIT_REFUSED_CONFIGURATION = 2


@dataclass(frozen=True)
class CrashPolicy:
    action: str
    max_respawns: int = 0

    def __str__(self) -> str:
        return f"{RESPAWN}:{self.max_respawns}" if self.action == RESPAWN else self.action

    @classmethod
    def parse(cls, text: str) -> CrashPolicy:
        """``respawn:N`` (N >= 1), ``shutdown`` or ``continue``; ValueError with the reason otherwise."""
        action, _, count = text.strip().partition(":")
        if action not in ACTIONS:
            raise ValueError(f"{text!r}: the policy must be respawn:N, shutdown or continue")
        if action != RESPAWN:
            if count:
                raise ValueError(f"{text!r}: only respawn takes a count")
            return cls(action)
        if not count.isdigit() or int(count) < 1:
            raise ValueError(f"{text!r}: respawn needs a count of at least 1 (respawn:3)")
        return cls(RESPAWN, int(count))


DEFAULT_RESPAWNS = 3
#: Per node name. Respawned: the path planner (it gets its task and the map again, both latched, and replans), the
#: motion planner (the latched behaviour and the measured posture start it again), the controller (its gains come
#: from the design cache; the sim's lockstep waits for it) and the viewer (no state). Stopped: the sim (the world is
#: its state), the task allocator (the tasks and who has them) and the behaviour layer (a new one would start its
#: agent as standing or landed wherever it is; not tried). The recorder goes on without: a second one would start
#: run.mcap again.
DEFAULT_POLICIES: dict[str, CrashPolicy] = {
    "path_planner": CrashPolicy(RESPAWN, DEFAULT_RESPAWNS),
    "motion_planner": CrashPolicy(RESPAWN, DEFAULT_RESPAWNS),
    "controller": CrashPolicy(RESPAWN, DEFAULT_RESPAWNS),
    "viewer": CrashPolicy(RESPAWN, DEFAULT_RESPAWNS),
    "sim_bridge": CrashPolicy(SHUTDOWN),
    "task_allocator": CrashPolicy(SHUTDOWN),
    "behavior": CrashPolicy(SHUTDOWN),
    "recorder": CrashPolicy(CONTINUE),
}


def parse_override(text: str) -> tuple[str, CrashPolicy]:
    """``NODE=POLICY`` -> (NODE, policy). NODE is a node name (every agent's, e.g. ``controller``) or one node's
    label (``/team_1/biped_2/controller``)."""
    node, sep, policy = text.partition("=")
    node = node.strip()
    if not sep or not node:
        raise ValueError(f"{text!r}: expected NODE=POLICY, e.g. controller=respawn:3 or /sim_bridge=shutdown")
    if not node.startswith("/") and node not in DEFAULT_POLICIES:
        raise ValueError(
            f"{text!r}: no node named {node!r} (names: {', '.join(DEFAULT_POLICIES)}; or a label "
            f"such as /team_1/biped_2/controller)"
        )
    return node, CrashPolicy.parse(policy)


def policies_for(
    nodes: Iterable[tuple[str, str]], overrides: Iterable[tuple[str, CrashPolicy]] = ()
) -> dict[str, CrashPolicy]:
    """label -> policy for ``nodes`` ((name, label) pairs): the default of the name, then the overrides in order
    (a later one wins). ValueError for an override's label that names none of the nodes."""
    nodes = list(nodes)
    policies = {label: DEFAULT_POLICIES[name] for name, label in nodes}
    labels = set(policies)
    for node, policy in overrides:
        if node.startswith("/") and node not in labels:
            raise ValueError(
                f"--on-crash {node}={policy}: no such node in this run (nodes: {', '.join(sorted(labels))})"
            )
        for name, label in nodes:
            if node in (name, label):
                policies[label] = policy
    return policies


def process_policy(policies: Iterable[CrashPolicy]) -> CrashPolicy:
    """The policy of a process of several nodes (``--compose``), the strictest of theirs: the process is the unit
    (one node's death ends them all, a respawn starts them all again), so it is stopped if one node would stop the
    run, respawned (at most as often as the least-respawned node allows) if one would be, and else let go."""
    policies = list(policies)
    if any(p.action == SHUTDOWN for p in policies):
        return CrashPolicy(SHUTDOWN)
    respawns = [p.max_respawns for p in policies if p.action == RESPAWN]
    return CrashPolicy(RESPAWN, min(respawns)) if respawns else CrashPolicy(CONTINUE)


def after_exit(policy: CrashPolicy, exit_code: int, respawns: int) -> tuple[str, str]:
    """(action, why) for a child that has exited with ``exit_code`` after ``respawns`` respawns this run."""
    if policy.action != RESPAWN:
        return policy.action, f"policy {policy}"
    if exit_code == EXIT_REFUSED_CONFIGURATION:
        return SHUTDOWN, "it refused its configuration: a respawn would too"
    if respawns >= policy.max_respawns:
        return SHUTDOWN, f"respawned {respawns} times already, the limit of {policy}"
    return RESPAWN, f"respawn {respawns + 1} of {policy.max_respawns}"


__all__ = [
    "ACTIONS",
    "CONTINUE",
    "CrashPolicy",
    "DEFAULT_POLICIES",
    "DEFAULT_RESPAWNS",
    "RESPAWN",
    "SHUTDOWN",
    "after_exit",
    "parse_override",
    "policies_for",
    "process_policy",
]
