"""Messages only the sim bridge builds, from its core's values (the shared conversions are urts_common's)."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from urts_common.conversions import make_header, make_point
from urts_interfaces.msg import ContactState, TargetDetection, TargetDetectionArray

#: The name of the sim's lockstep status on /diagnostics (the launcher and the benches read it by this name).
LOCKSTEP_STATUS = "sim_bridge: lockstep"


def contact_state(stamp, contact) -> ContactState:
    """A biped's feet (core.biped.FootContact) as urts_interfaces/ContactState; no ZMP without load."""
    return ContactState(
        header=make_header(stamp),
        left_normal_force=float(contact.left_normal_force),
        right_normal_force=float(contact.right_normal_force),
        zmp=make_point(contact.zmp if contact.zmp_valid else np.zeros(3)),
        zmp_valid=bool(contact.zmp_valid),
        left_contact=bool(contact.left_contact),
        right_contact=bool(contact.right_contact),
    )


def detections(stamp, found) -> TargetDetectionArray:
    """Victims seen for the first time (core.perception.Detection) as one TargetDetectionArray."""
    header = make_header(stamp)
    return TargetDetectionArray(
        header=header,
        detections=[
            TargetDetection(
                header=header,
                victim_id=d.victim_id,
                position=make_point(d.position),
                agent=d.agent,
                range=float(d.range),
            )
            for d in found
        ],
    )


def lockstep_status(stamp, sim_time: float, step: int, rtf: float, enabled: bool, lockstep, links) -> DiagnosticArray:
    """The sim's lockstep figures (core.lockstep.Lockstep, core.links.DegradedLink per agent) on /diagnostics:
    totals, then per agent its misses, its mean answer wait and the periods that mean is over."""
    misses = lockstep.misses
    values = (
        [
            KeyValue(key="sim_time", value=f"{sim_time:.3f}"),
            KeyValue(key="step", value=str(step)),
            KeyValue(key="real_time_factor", value=f"{rtf:.3f}"),
            KeyValue(key="lockstep", value=str(enabled).lower()),
            KeyValue(key="missed_steps", value=str(lockstep.total_misses)),
            KeyValue(key="best_effort_sent", value=str(sum(link.sent for link in links))),
            KeyValue(key="best_effort_dropped", value=str(sum(link.dropped for link in links))),
        ]
        + [KeyValue(key=f"missed_steps{ns}", value=str(n)) for ns, n in misses.items()]
        + [
            KeyValue(key=f"mean_answer_wait_ms{ns}", value=f"{1e3 * lockstep.mean_answer_wait_s(ns):.3f}")
            for ns in misses
        ]
        + [KeyValue(key=f"answered_periods{ns}", value=str(n)) for ns, n in lockstep.answers_timed.items()]
    )
    status = DiagnosticStatus(
        level=DiagnosticStatus.OK if lockstep.total_misses == 0 else DiagnosticStatus.WARN,
        name=LOCKSTEP_STATUS,
        hardware_id="urts_sim",
        message=f"rtf {rtf:.2f}, {lockstep.total_misses} missed steps",
        values=values,
    )
    return DiagnosticArray(header=make_header(stamp, ""), status=[status])
