"""node_main.quiet_half_built_task: quiet about rclpy's half-built Task at exit, nothing else."""

import gc
import sys

from urts_common.node_main import quiet_half_built_task


class Future:
    def __del__(self):
        if self._exception is not None:  # like rclpy.task.Future.__del__ on an object whose __init__ failed
            pass


class Other:
    def __del__(self):
        raise ValueError("a real problem")


def test_only_the_half_built_task_message_is_quiet(capsys):
    previous = sys.unraisablehook
    sys.unraisablehook = quiet_half_built_task
    try:
        Future()
        gc.collect()
        assert capsys.readouterr().err == ""
        Other()
        gc.collect()
        assert "a real problem" in capsys.readouterr().err
    finally:
        sys.unraisablehook = previous
