"""Run urts_planning nodes as real processes over loopback DDS, with a sim clock driven by the test."""

import os

from rosgraph_msgs.msg import Clock
from support import RosProbe, start_node, stop_node  # noqa: F401  (shared: tests/support.py)

from urts_common.conversions import to_time


class SimClockProbe(RosProbe):
    """A probe that also owns /clock: ``advance`` steps sim time while spinning."""

    def __init__(self, domain_id: int, name: str = "urts_planning_probe"):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        super().__init__(domain_id, name)
        self.sim_time = 0.0
        self.clock_pub = self.node.create_publisher(Clock, "/clock", 10)

    def advance(self, seconds: float, step: float = 0.05, on_step=None) -> None:
        """Sim time forward by ``seconds`` at about one step per wall 10 ms (nodes need wall time to react)."""
        end = self.sim_time + seconds
        while self.sim_time < end - 1e-9:
            self.sim_time += step
            self.clock_pub.publish(Clock(clock=to_time(self.sim_time)))
            if on_step is not None:
                on_step(self.sim_time)
            self.executor.spin_once(timeout_sec=0.01)

    def advance_until(self, predicate, limit: float, step: float = 0.05, on_step=None) -> float:
        """Advance until ``predicate()``; returns the sim time it took (or inf)."""
        start = self.sim_time
        while self.sim_time - start < limit:
            self.advance(step, step, on_step)
            if predicate():
                return self.sim_time - start
        return float("inf")
