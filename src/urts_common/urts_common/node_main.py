"""The one ``main`` of every URTS node process: build the node (or nodes), spin, shut down quietly.

A node whose parameters or scenario cannot work raises at construction; the
process then prints ``<program>: error: <cause>`` and exits with code 2 (bad input, as the
launcher does), before it has published anything. Ctrl-C and the launcher's
SIGINT / SIGTERM end the spin, or the node's construction, without a traceback.

``run_composed`` runs several nodes in one process, spun by one executor (the launcher's ``--compose``): each
is built with its own ``--ros-args`` (name, namespace, parameters) and without the process's global arguments,
so each is still its own node on the graph.
"""

from __future__ import annotations

import importlib
import signal
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.clock_type import ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.time import Time
from rclpy.time_source import TimeSource

from urts_common.lean_executor import LeanExecutor
from urts_common.scenario import ScenarioError

EXIT_BAD_INPUT = 2
CONFIG_ERRORS: tuple[type[BaseException], ...] = (ScenarioError, ValueError, KeyError)
INTERRUPTED_TAKE = "Unable to convert call argument"


def _shutdown() -> None:
    """``rclpy.try_shutdown()``, quiet when a signal's handler shuts the context down at the same moment (rcl then
    reports "rcl_shutdown already called")."""
    try:
        rclpy.try_shutdown()
    except RuntimeError:
        if rclpy.ok():
            raise


def run_node(
    factory: Callable,
    program: str,
    args=None,
    spin: Callable | None = None,
    config_errors: tuple[type[BaseException], ...] = CONFIG_ERRORS,
) -> int:
    """Exit code of a node process: 0 after a normal shutdown, 2 when ``factory()`` refused its configuration.

    ``spin(node)`` replaces the LeanExecutor's spin (``_spin_together`` of the one node) for nodes with their own
    loop (the sim bridge).
    """
    spin_nodes = _spin_together if spin is None else lambda nodes: spin(nodes[0])
    return _run([(program, factory)], args, spin_nodes, config_errors)


#: Ends the ROS arguments of one node in ``run_composed``'s command line (rcl's own terminator).
END_OF_NODE = "--"


def composed_args(nodes: Sequence[tuple[str, list[str]]]) -> list[str]:
    """``run_composed``'s command line for ``nodes``: (``package.module:NodeClass``, the node's ``--ros-args``)."""
    return [word for code, ros_args in nodes for word in (code, *ros_args, END_OF_NODE)]


def run_composed(argv: Sequence[str] | None = None) -> int:
    """Exit code of a process of several nodes (``composed_args``; default: ``sys.argv[1:]``), spun by one
    LeanExecutor. A node's ``NodeClass`` must pass its keyword arguments on to ``Node.__init__``.

    The process is the unit: an exception in any node's callback ends them all (the launcher's crash policy then
    applies to the process). A node refusing its configuration exits the process with code 2, naming it."""
    words = list(sys.argv[1:] if argv is None else argv)
    factories = []
    while words:
        end = words.index(END_OF_NODE)
        code, ros_args, words = words[0], words[1:end], words[end + 1 :]
        factories.append((_node_label(ros_args), _node_factory(code, ros_args)))
    return _run(factories, [], _spin_together)


def _node_factory(code: str, ros_args: list[str]) -> Callable:
    """The node's class is imported now, while a SIGINT still ends the process at once (python_argv)."""
    module, _, name = code.partition(":")
    node_class = getattr(importlib.import_module(module), name)
    # The node's own arguments only: the process's would rename every node in it.
    return lambda: node_class(cli_args=ros_args, use_global_arguments=False)


def _node_label(ros_args: list[str]) -> str:
    """``/ns/name`` from a node's ``-r __node:=name -r __ns:=/ns`` (for its error messages)."""
    remaps = dict(word.split(":=", 1) for word in ros_args if word.startswith(("__node:=", "__ns:=")))
    return f"{remaps.get('__ns', '').rstrip('/')}/{remaps['__node']}"


def share_clock(nodes) -> None:
    """One /clock subscription for all of a process's sim-time nodes: the first's drives every node's clock.

    Each rclpy node has its own TimeSource, and with ``use_sim_time`` each subscribes to /clock, so a process of
    four nodes takes four /clock callbacks a period, each a pass of the executor (with rclpy's own executor, a
    rebuild of its wait set: docs/decisions.md, "One /clock subscription per process"). The other
    nodes' sources leave their subscriptions (``TimeSource.detach_node``) and their clocks are attached to the
    first's; ``use_sim_time`` still reads true on each node. rclpy keeps a node's TimeSource in ``_time_source``;
    a node without one keeps its own subscription."""
    sources = [_sim_time_source(node) for node in nodes]
    carrier = next((s for s in sources if s is not None), None)
    for node, source in zip(nodes, sources):
        if source is not None and source is not carrier:
            source.detach_node()
            carrier.attach_clock(node.get_clock())


def clock_driver(node) -> Callable[[int], None] | None:
    """For the node that publishes /clock (the sim bridge): its TimeSource leaves /clock, and the returned
    ``set_time(stamp_ns)`` sets the node's sim time directly (no DDS round trip to itself, no callback a period).
    None when the node does not run on sim time (its clock stays the system's)."""
    source = _sim_time_source(node)
    if source is None:
        return None
    source.detach_node()
    clock = node.get_clock()
    return lambda stamp_ns: clock.set_ros_time_override(Time(nanoseconds=stamp_ns, clock_type=ClockType.ROS_TIME))


def _sim_time_source(node) -> TimeSource | None:
    """The node's TimeSource (rclpy's ``Node._time_source``) when it runs on sim time, else None."""
    source = getattr(node, "_time_source", None)
    return source if isinstance(source, TimeSource) and source.ros_time_is_active else None


def _spin_together(nodes) -> None:
    """Spin ``nodes`` on one LeanExecutor (urts_common.lean_executor: rclpy's SingleThreadedExecutor spent about a
    third of a composed agent's CPU in its own machinery) until the context is shut down."""
    share_clock(nodes)
    executor = LeanExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        executor.spin()
    finally:
        executor.shutdown()


def _run(
    factories: Sequence[tuple[str, Callable]],
    args,
    spin: Callable,
    config_errors: tuple[type[BaseException], ...] = CONFIG_ERRORS,
) -> int:
    """Build each (program, factory)'s node in order, ``spin(nodes)``, shut down: the exit code (``run_node``)."""
    # Before the spin, not at its end: a Task cut short by a signal in the spin is collected with the interrupt's
    # traceback, before the spin's ``finally`` runs.
    sys.unraisablehook = quiet_about_the_stop
    try:
        # The launcher's children end at once on a SIGINT while they import (urts_bringup.processes.python_argv);
        # from here on it is Python's KeyboardInterrupt again, which rclpy's handler chains to.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        rclpy.init(args=args)
    except KeyboardInterrupt:
        _shutdown()
        return 0
    nodes = []
    try:
        for program, factory in factories:
            nodes.append(factory())
    except BaseException as exc:
        rclpy_was_ok = rclpy.ok()
        for node in nodes:
            node.destroy_node()
        _shutdown()
        if isinstance(exc, KeyboardInterrupt) or not rclpy_was_ok:
            return 0  # a stop signal came while the node was being built: whatever failed, it was told to stop
        if isinstance(exc, config_errors):
            print(f"{program}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        raise
    try:
        spin(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        # A signal that lands while the executor is taking a message turns into pybind11's "Unable to convert
        # call argument '0' to Python object" from take_message, at times before the context reads as shut
        # down (tests/test_clean_stop.py saw it once in ten). Only that error, or one after the shutdown, is quiet.
        if rclpy.ok() and INTERRUPTED_TAKE not in str(exc):
            raise
    finally:
        for node in nodes:
            node.destroy_node()
        _shutdown()
    return 0


def quiet_about_the_stop(unraisable) -> None:
    """``sys.unraisablehook`` of a node process, quiet about two messages of a stop and about nothing else:

    * an rclpy Task whose construction the shutdown cut short (its ``__del__`` then lacks ``_exception``:
      "Exception ignored in Future.__del__", seen once at the end of a composed agent process,
      tests/test_lost_agent.py);
    * the stop signal's KeyboardInterrupt raised inside a finalizer that the garbage collector ran at that
      moment (seen once in the sim bridge, tests/test_attack.py): Python can only drop it there, and the stop
      goes on without it, since rclpy's signal handler has already shut the context down, which ends the spin.
    """
    exc = unraisable.exc_value
    if isinstance(exc, KeyboardInterrupt):
        return
    where = getattr(unraisable.object, "__qualname__", "")
    if isinstance(exc, AttributeError) and "_exception" in str(exc) and where == "Future.__del__":
        return
    sys.__unraisablehook__(unraisable)
