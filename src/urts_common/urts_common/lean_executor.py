"""LeanExecutor: rclpy's SingleThreadedExecutor, with its wait set kept between passes and subscription and timer
callbacks called in place.

Why: py-spy put about a third of a composed agent process's CPU (four nodes, one executor) in rclpy's executor
machinery. Every pass of ``Executor._wait_for_ready_callbacks`` gathers every node's entities again, enters each
handle with an ExitStack, builds a new ``_rclpy.WaitSet``, walks every entity after the wait, wraps each ready one
in a Task and a coroutine whose handler triggers the executor's guard condition twice (so that the next wait wakes
for nothing), and ``spin_once(timeout_sec)`` makes a new rcl Timer for its timeout on every call. Measured
(/tmp/mb micro-benchmark: a process of 1 busy + 3 idle nodes, each idle one with 3 subscriptions, 3 publishers, a
timer and rclpy's 7 parameter / type-description services, taking nav_msgs/Odometry every 2 ms; CPU per message
taken, ``time.process_time``, all of the process's threads; 3 runs each, alternating, on a shared 2-core machine):
SingleThreadedExecutor 822 us (774-1079), LeanExecutor 436 us (391-469), medians (ranges); a second set 803 us
vs 321 us, of which the spinning thread's (``time.thread_time``) 758 us vs 283 us. Of what is left, a probe put
about 240 us in the take of the Odometry (rcl and its conversion to Python) and the callback, most of the rest in
``rcl_wait`` over the wait set's ~50 entities.

A pass here (verified against rclpy 7.1.6, ``rclpy/executors.py``):

* The wait set (one ``_rclpy.WaitSet``, its handle lists and the ready pointer -> entity maps) is built once and
  kept until the nodes or their entities change. rclpy says when: ``Node._wake_executor`` calls ``wake()`` when a
  node creates or destroys an entity and at ``destroy_node``; ``add_node`` / ``remove_node`` and ``shutdown`` (and
  the context's shutdown, through ``wake``) say so here. A handle found destroyed (an entity destroyed other than
  through its node) also rebuilds it.
* The handles in the wait set stay entered (their context managers, which rclpy enters around each wait) while it
  holds them, so that nothing it waits on is destroyed under it: a destroyed entity goes when they are let go, at
  once after a change if no pass is running, else at the end of the pass. A callback of the same pass that comes to
  a destroyed entity finds its handle refusing (InvalidHandle) and skips it, as rclpy does.
* The timeout goes to ``WaitSet.wait``; a wake that brings no work (the executor's guard) waits again for what is
  left of it.
* A ready subscription or timer is taken and its callback called in place, inside its callback group's
  ``beginning_execution`` / ``ending_execution`` as rclpy's handler does; services, clients, guard conditions,
  waitables (QoS event handlers) and coroutine callbacks go through rclpy's own ``_make_handler`` Task, run at once.
  A callback's exception propagates out of ``spin_once``, as SingleThreadedExecutor raises it.
* Everything ready after one wait is handled in that ``spin_once`` (rclpy handles one entity per call and the rest
  of the same wait in the next calls, before it waits again); the order is rclpy's within a node (waitables first,
  then timers, subscriptions, guard conditions, clients, services), across nodes kind by kind (rclpy: node by node,
  in the order of a set).
* While rclpy Tasks are pending (``create_task``, a coroutine callback that awaits, a Future's done callbacks) or
  after ``shutdown()``, a pass is rclpy's own (``SingleThreadedExecutor._spin_once_impl``), so that their
  scheduling and callback-group exclusion are rclpy's.

rclpy internals relied on (rclpy 7.1.6): ``Executor._guard``, ``_sigint_gc``, ``_context``, ``_is_shutdown``,
``_tasks`` / ``_tasks_lock``, ``_cb_iter``, ``_make_handler`` and the ``_take_*`` methods,
``SingleThreadedExecutor._spin_once_impl``; ``Subscription._callback_type``, ``GuardCondition._executor_triggered``;
the ``_rclpy.WaitSet`` API (``clear_entities``, ``add_*``, ``wait``, ``get_ready_entities``) and the handles'
``pointer``; ``Node._wake_executor`` being called on every entity change.
"""

from __future__ import annotations

import inspect
import time
from functools import partial
from threading import RLock

from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor, TimeoutObject
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities

_MESSAGE_ONLY = Subscription.CallbackType.MessageOnly


def _message(subscription):
    """The callback's arguments for the message taken (None: none was there)."""
    taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
    if taken is None:
        return None
    return (taken[0],) if subscription._callback_type is _MESSAGE_ONLY else taken


def _tick(timer):
    timer.handle.call_timer()
    return ()


class _Plan:
    """One build of the wait set: the handles to add before each wait, and where each ready pointer leads."""

    __slots__ = ("wait_set", "adds", "waitables", "guards", "timers", "subscriptions", "clients", "services")


class LeanExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor with much less Python per pass (module docstring). Spin it from one thread."""

    def __init__(self, *, context=None) -> None:
        # Held by the spinning thread through a pass: another thread's change must not let go of the handles that a
        # wait is using (the same thread may: its wait is over).
        self._pass_lock = RLock()
        self._plan: _Plan | None = None
        self._held: list = []
        self._stale = True
        super().__init__(context=context)

    # ------------------------------------------------------------------ changes

    def wake(self) -> None:
        self._changed()
        super().wake()

    def add_node(self, node) -> bool:
        added = super().add_node(node)
        self._changed()
        return added

    def remove_node(self, node) -> None:
        super().remove_node(node)
        self._changed()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = super().shutdown(timeout_sec)
        self._changed()
        return done

    def _changed(self) -> None:
        """The next pass builds the wait set again; the handles are let go now if no wait is using them."""
        self._stale = True
        if self._pass_lock.acquire(blocking=False):
            try:
                self._release()
            finally:
                self._pass_lock.release()

    def _release(self) -> None:
        held, self._held, self._plan = self._held, [], None
        for handle in held:
            handle.__exit__(None, None, None)

    # ------------------------------------------------------------------ passes

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False) -> None:
        if self._tasks or self._is_shutdown:
            return super()._spin_once_impl(timeout_sec, wait_condition)
        # What rclpy's generator still had to yield from its last wait is ready again at the next one.
        self._cb_iter = None
        with self._pass_lock:
            try:
                self._pass(timeout_sec, wait_condition)
            finally:
                if self._stale:
                    self._release()

    def _pass(self, timeout_sec, condition) -> None:
        """Wait (up to ``timeout_sec``) until something is ready, and handle all of it; rclpy's loop of
        ``_wait_for_ready_callbacks`` without its Timer and its Tasks."""
        if isinstance(timeout_sec, TimeoutObject):
            timeout_sec = timeout_sec.timeout
        timeout_ns = timeout_sec_to_nsec(timeout_sec)
        deadline = time.monotonic_ns() + timeout_ns
        while not condition():
            plan = self._plan
            if self._stale or plan is None:
                plan = self._build()
            wait_set = plan.wait_set
            wait_set.clear_entities()
            for add, handles in plan.adds:
                for handle in handles:
                    add(handle)
            for _, waitable, _ in plan.waitables:
                waitable.add_to_wait_set(wait_set)
            for _, guard, _ in plan.guards.values():
                if guard._executor_triggered:  # ready at an earlier wait, not handled yet (as rclpy retriggers it)
                    guard.trigger()
            wait_set.wait(timeout_ns)
            if self._is_shutdown:
                return
            if not self._context.ok():
                raise ExternalShutdownException()
            if self._handle_ready(plan):
                return
            if timeout_ns == 0:
                return
            if timeout_ns > 0:
                timeout_ns = deadline - time.monotonic_ns()
                if timeout_ns <= 0:
                    return

    def _handle_ready(self, plan: _Plan) -> bool:
        """Run what the last wait found ready; whether there was any."""
        wait_set = plan.wait_set
        # All of it is read off the wait set before a callback runs: a callback may change the plan, or spin this
        # executor again (on the same wait set).
        ready = [entry for entry in plan.waitables if entry[1].is_ready(wait_set)]
        for kind, found in (("timer", plan.timers), ("subscription", plan.subscriptions)):
            ready += [found[p] for p in wait_set.get_ready_entities(kind) if p in found]
        for pointer in wait_set.get_ready_entities("guard_condition"):
            if pointer in plan.guards:  # guard conditions are taken by the wait: marked, as rclpy marks them
                plan.guards[pointer][1]._executor_triggered = True
        ready += [entry for entry in plan.guards.values() if entry[1]._executor_triggered]
        for kind, found in (("client", plan.clients), ("service", plan.services)):
            ready += [found[p] for p in wait_set.get_ready_entities(kind) if p in found]
        for call, entity, node in ready:
            call(entity, node)
        return bool(ready)

    def _build(self) -> _Plan:
        """The wait set of the nodes' entities as they are now, their handles entered."""
        self._stale = False
        self._release()
        plan = _Plan()
        count = NumberOfEntities()
        handles = {kind: [] for kind in ("subscription", "guard_condition", "timer", "client", "service")}
        plan.timers, plan.subscriptions, plan.guards, plan.clients, plan.services = {}, {}, {}, {}, {}
        plan.waitables = []

        def by_rclpy(take):
            return partial(self._run_handler, take=take)

        in_place = {"timer": self._call_timer, "subscription": self._call_subscription}
        for node in self.get_nodes():
            for kind, entities, found, take in (
                ("timer", node.timers, plan.timers, self._take_timer),
                ("subscription", node.subscriptions, plan.subscriptions, self._take_subscription),
                ("guard_condition", node.guards, plan.guards, self._take_guard_condition),
                ("client", node.clients, plan.clients, self._take_client),
                ("service", node.services, plan.services, self._take_service),
            ):
                for entity in entities:
                    if self._enter(entity.handle):
                        handles[kind].append(entity.handle)
                        # a coroutine callback goes to rclpy's Task; decided once per build, not per call
                        call = in_place.get(kind)
                        if call is None or inspect.iscoroutinefunction(entity.callback):
                            call = by_rclpy(take)
                        found[entity.handle.pointer] = (call, entity, node)
            for waitable in node.waitables:
                if self._enter(waitable):
                    plan.waitables.append((by_rclpy(self._take_waitable), waitable, node))
                    count += waitable.get_num_entities()
        for guard in (self._guard, self._sigint_gc):
            if self._enter(guard.handle):
                handles["guard_condition"].append(guard.handle)
        self._context.handle.__enter__()  # as rclpy does around its wait (raises if the context is gone)
        self._held.append(self._context.handle)
        plan.wait_set = _rclpy.WaitSet(
            count.num_subscriptions + len(handles["subscription"]),
            count.num_guard_conditions + len(handles["guard_condition"]),
            count.num_timers + len(handles["timer"]),
            count.num_clients + len(handles["client"]),
            count.num_services + len(handles["service"]),
            count.num_events,
            self._context.handle,
        )
        ws = plan.wait_set
        plan.adds = [
            (ws.add_subscription, handles["subscription"]),
            (ws.add_guard_condition, handles["guard_condition"]),
            (ws.add_timer, handles["timer"]),
            (ws.add_client, handles["client"]),
            (ws.add_service, handles["service"]),
        ]
        self._plan = plan
        return plan

    def _enter(self, handle) -> bool:
        """Enter ``handle`` for the plan's life; False when it is destroyed already (rclpy leaves it out too)."""
        try:
            handle.__enter__()
        except InvalidHandle:
            return False
        self._held.append(handle)
        return True

    # ------------------------------------------------------------------ callbacks

    def _call_subscription(self, subscription, node) -> None:
        self._call(subscription, _message)

    def _call_timer(self, timer, node) -> None:
        # rclpy checks a ready timer again before it takes it (rcl reports cancelled timers ready)
        try:
            with timer.handle:
                ready = timer.handle.is_timer_ready()
        except InvalidHandle:
            self._stale = True
            return
        if ready:
            self._call(timer, _tick)

    def _call(self, entity, take) -> None:
        """``entity.callback(*take(entity))`` inside its callback group's execution, as rclpy's handler runs it
        (``take`` returns None: nothing to do)."""
        group = entity.callback_group
        if not group.beginning_execution(entity):
            return
        try:
            try:
                with entity.handle:
                    args = take(entity)
            except InvalidHandle:  # destroyed since the wait, by a callback of this pass or not through its node
                self._stale = True
                return
            if args is not None:
                entity.callback(*args)
        finally:
            group.ending_execution(entity)

    def _run_handler(self, entity, node, take) -> None:
        """rclpy's own handling of ``entity`` (``_make_handler``'s Task), run now; a Task that awaits stays in
        ``_tasks`` for rclpy's passes, a finished one leaves it, raising its callback's exception."""
        if not entity.callback_group.can_execute(entity):
            return
        task = self._make_handler(entity, node, take)
        task()
        if task.done():
            with self._tasks_lock:
                self._tasks.remove((task, entity, node))
            task.result()
