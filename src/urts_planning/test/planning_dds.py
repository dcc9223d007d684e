"""Run urts_planning nodes as real processes over loopback DDS, with a sim clock driven by the test."""

from support import SimClockProbe, start_node, stop_node  # noqa: F401  (shared: tests/support.py)
