"""When a run ends, and with which exit code (issue 11: a mission that ends when it is done).

ROS-free: it reads the last /mission (urts_interfaces/MissionStatus, or
anything with the same fields) and the sim time.

* ``EXIT_COMPLETE`` (0): the ground station reports the mission complete --
  the area seen reaches its ``complete_coverage`` and every victim found is
  served (urts_planning.core.allocator).
* ``EXIT_INCOMPLETE`` (3): the duration ran out first, or no agent can finish
  it any more: every agent is lost or failed, or victims wait and no biped is
  left to serve them.
"""

from __future__ import annotations

from dataclasses import dataclass

from urts_common import topics

EXIT_COMPLETE = 0
EXIT_INCOMPLETE = 3
#: Health names (MissionStatus.agent_health) of an agent that will not work again; FALLEN may still recover.
GONE = ("LOST", "FAILED")


@dataclass(frozen=True)
class MissionEnd:
    code: int
    reason: str


def cannot_finish(mission) -> str | None:
    """Why no agent can finish the mission any more, or None while some can."""
    health = dict(zip(mission.agents, mission.agent_health))
    working = [name for name, h in health.items() if h not in GONE]
    if health and not working:
        return "every agent is lost or failed"
    waiting = mission.victims_found - mission.victims_rescued
    bipeds = [name for name in working if topics.parse_namespace(name)[2] == "biped"]
    if health and waiting > 0 and not bipeds:
        return f"{waiting} found victim(s) wait and no biped is left to serve them"
    return None


def mission_end(mission, sim_time: float, duration: float) -> MissionEnd | None:
    """The end of the run now, or None while it goes on."""
    if mission is not None and mission.complete:
        return MissionEnd(EXIT_COMPLETE, f"mission complete at {sim_time:.1f} sim s")
    hopeless = cannot_finish(mission) if mission is not None else None
    if hopeless:
        return MissionEnd(EXIT_INCOMPLETE, f"the mission cannot complete: {hopeless}")
    if sim_time >= duration:
        return MissionEnd(EXIT_INCOMPLETE, f"reached {duration:g} sim s before the mission completed")
    return None


__all__ = ["EXIT_COMPLETE", "EXIT_INCOMPLETE", "MissionEnd", "cannot_finish", "mission_end"]
