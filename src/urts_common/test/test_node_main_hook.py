"""node_main.quiet_about_the_stop: quiet about rclpy's half-built Task and a stop signal in a finalizer, nothing
else."""

import gc
import sys

from urts_common.node_main import quiet_about_the_stop, run_node


class Future:
    def __del__(self):
        if self._exception is not None:  # like rclpy.task.Future.__del__ on an object whose __init__ failed
            pass


class InterruptedFinalizer:
    def __del__(self):
        raise KeyboardInterrupt  # the stop signal, landing while the collector runs a finalizer


class Other:
    def __del__(self):
        raise ValueError("a real problem")


def test_only_the_half_built_task_message_is_quiet(capsys):
    previous = sys.unraisablehook
    sys.unraisablehook = quiet_about_the_stop
    try:
        Future()
        InterruptedFinalizer()
        gc.collect()
        assert capsys.readouterr().err == ""
        Other()
        gc.collect()
        assert "a real problem" in capsys.readouterr().err
    finally:
        sys.unraisablehook = previous


class StubNode:
    def destroy_node(self):
        pass


def test_the_hook_is_in_force_while_the_node_spins():
    hooks_seen = []

    def spin_until_interrupted(node):
        hooks_seen.append(sys.unraisablehook)
        raise KeyboardInterrupt

    previous = sys.unraisablehook
    try:
        assert run_node(StubNode, "stub", args=[], spin=spin_until_interrupted) == 0
    finally:
        sys.unraisablehook = previous
    assert hooks_seen == [quiet_about_the_stop]
