"""The one ``main`` of every URTS node process: build the node, spin it, shut down quietly.

A node whose parameters or scenario cannot work raises at construction; the
process then prints ``<program>: error: <cause>`` and exits with code 2 (bad input, as the
launcher does), before it has published anything. Ctrl-C and the launcher's
SIGINT / SIGTERM end the spin, or the node's construction, without a traceback.
"""
from __future__ import annotations

import signal
import sys
from typing import Callable, Optional, Tuple, Type

import rclpy
from rclpy.executors import ExternalShutdownException

from urts_common.scenario import ScenarioError

EXIT_BAD_INPUT = 2
CONFIG_ERRORS: Tuple[Type[BaseException], ...] = (ScenarioError, ValueError, KeyError)
INTERRUPTED_TAKE = "Unable to convert call argument"


def _shutdown() -> None:
    """``rclpy.try_shutdown()``, quiet when a signal's handler shuts the context down at the same moment (rcl then
    reports "rcl_shutdown already called")."""
    try:
        rclpy.try_shutdown()
    except RuntimeError:
        if rclpy.ok():
            raise


def run_node(factory: Callable, program: str, args=None, spin: Optional[Callable] = None,
             config_errors: Tuple[Type[BaseException], ...] = CONFIG_ERRORS) -> int:
    """Exit code of a node process: 0 after a normal shutdown, 2 when ``factory()`` refused its configuration.

    ``spin(node)`` replaces ``rclpy.spin(node)`` for nodes with their own loop (the sim bridge).
    """
    try:
        # The launcher's children end at once on a SIGINT while they import (urts_bringup.processes.python_argv);
        # from here on it is Python's KeyboardInterrupt again, which rclpy's handler chains to.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        rclpy.init(args=args)
    except KeyboardInterrupt:
        _shutdown()
        return 0
    try:
        node = factory()
    except BaseException as exc:
        rclpy_was_ok = rclpy.ok()
        _shutdown()
        if isinstance(exc, KeyboardInterrupt) or not rclpy_was_ok:
            return 0  # a stop signal came while the node was being built: whatever failed, it was told to stop
        if isinstance(exc, config_errors):
            print(f"{program}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        raise
    try:
        (spin or rclpy.spin)(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        # A signal that lands while the executor is taking a message turns into pybind11's "Unable to convert
        # call argument '0' to Python object" from take_message, at times before the context reads as shut
        # down (tests/test_clean_stop.py saw it once in ten). Only that error, or one after the shutdown, is quiet.
        if rclpy.ok() and INTERRUPTED_TAKE not in str(exc):
            raise
    finally:
        node.destroy_node()
        _shutdown()
    return 0
