"""Properties over random input sequences (hypothesis).

* The FSM always has exactly one behaviour, and it is one of its kind's (never undefined).
* It never rests in a behaviour whose motion is unsupported (running, climbing).
* It never moves while an action runs: action and exception behaviours carry no
  path, and a timed action (look-around, get or put supplies) is never left for
  a moving behaviour before its time is up unless an exception intervened.
* FAILED is permanent; task progress stays in [0, 1] and never goes back within a task.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from urts_behavior.core.behaviors import Behavior, Category, behaviors_of, category_of, health_of, is_supported
from urts_behavior.core.machine import AgentPose, BehaviorMachine, MachineConfig
from urts_behavior.core.task import TaskSpec
from urts_behavior.core.transitions import EXCEPTIONS, TIMED, Event
from urts_common.msg_enums import AgentKind, Health, TaskKind

B = Behavior
TIMED_ACTIONS = {b for b, (_, event) in TIMED.items() if event == Event.ACTION_DONE}

PLACES = [(0, 0), (1, 0), (2, 0), (2, 2), (0, 2), (1.5, 0.05), (-1, 1)]
PATHS = [
    [],
    [(0, 0), (1, 0), (2, 0)],
    [(0, 0), (2, 0), (2, 2)],
    [(1, 0), (1, 2), (-1, 1)],
    [(0, 0), (1, 0), (1.5, 0, 0.4)],  # a step up: climbing
    [(2, 2), (0, 2), (0, 0)],
]

places = st.sampled_from(PLACES)
inputs = st.one_of(
    # a task along one of the paths (so plans and tasks agree as often as they would in a run)
    st.tuples(
        st.just("task"),
        st.sampled_from(list(TaskKind)),
        st.sampled_from(range(1, len(PATHS))),
        st.sampled_from(["a", "b", "c"]),
        st.sampled_from([0.0, 0.0, 10.0]),
    ),
    st.tuples(st.just("end_task"), st.sampled_from(["a", "b", "c"])),
    st.tuples(st.just("plan"), st.sampled_from(range(len(PATHS)))),
    st.tuples(
        st.just("planner"),
    ),
    st.tuples(
        st.just("planner"),
    ),  # a plan for the current task
    st.tuples(
        st.just("odom"), places, st.floats(-np.pi, np.pi), st.sampled_from([0.0, 0.0, 0.0, 1.3]), st.floats(0.01, 0.3)
    ),
    st.tuples(
        st.just("reference"),
    ),
    st.tuples(st.just("tick"), st.sampled_from([0.05, 0.5, 1.0, 2.5, 9.0])),
    # the agent does what it was told: odom at the end of its segment, facing its target heading
    st.tuples(
        st.just("advance"),
    ),
    st.tuples(
        st.just("advance"),
    ),
    # tilted (or back upright) for a while
    st.tuples(st.just("tumble"), st.sampled_from([0.0, 1.3]), st.sampled_from([0.1, 0.3, 1.2])),
)


def to_points(path, z):
    pts = np.array([tuple(p) + (0.0,) if len(p) == 2 else p for p in path], dtype=float).reshape(-1, 3)
    if z > 0 and len(pts):
        pts[:, 2] = np.maximum(pts[:, 2], z)
    return pts


def run(kind, sequence):
    config = MachineConfig.for_kind(
        kind, run_priority=5.0, land_after_idle_s=5.0, max_recovery_attempts=1, measurement_timeout_s=3.0
    )
    cruise = 3.0 if kind == AgentKind.UAV else 0.0
    height = BIPED = 0.3
    if kind == AgentKind.UAV:
        height = 0.0
    t = 0.0
    m = BehaviorMachine(kind, t, config, pose=AgentPose(np.array([0.0, 0.0, height])))
    own = behaviors_of(kind)
    failed = False
    progress = (None, 0.0)
    for item in sequence:
        before, since = m.state, m.snapshot().since
        op = item[0]
        if op == "task":
            _, tkind, path_index, tid, priority = item
            route = to_points(PATHS[path_index], cruise)
            waypoints = route[1:] if tkind == TaskKind.SEARCH else np.zeros((0, 3))
            step = m.on_task(TaskSpec(tid, tkind, waypoints, route[-1] * [1, 1, 0], priority), t)
        elif op == "end_task":
            step = m.on_task_ended(item[1], t)
        elif op == "plan":
            step = m.on_plan(to_points(PATHS[item[1]], cruise), t)
        elif op == "odom":
            _, (x, y), yaw, tilt, dt = item
            t += dt
            airborne_z = cruise if m.state not in (B.LANDED, B.LANDING) else 0.0
            z = BIPED if kind == AgentKind.BIPED else airborne_z
            step = m.on_odom(AgentPose(np.array([x, y, z]), yaw, tilt), t)
        elif op == "planner":
            route = m.task.route() if m.task is not None else np.zeros((0, 3))
            step = m.on_plan(
                np.vstack([m.pose.position * [1, 1, 0] + [0, 0, cruise], route]) if len(route) else route, t
            )
        elif op == "reference":
            step = m.on_reference(t)
        elif op == "advance":
            snap = m.snapshot()
            goal = snap.segment[-1] if len(snap.segment) else m.pose.position
            z = BIPED if kind == AgentKind.BIPED else goal[2]
            t += 0.1
            m.on_reference(t)  # the motion planner streams references while the agent moves
            step = m.on_odom(AgentPose(np.array([goal[0], goal[1], z]), snap.target_yaw, m.pose.tilt), t)
        elif op == "tumble":
            _, tilt, duration = item
            steps = []
            for _ in range(int(duration / 0.05)):
                t += 0.05
                steps.append(m.on_odom(AgentPose(m.pose.position, m.pose.yaw, tilt), t))
            step = steps[-1]
            for extra in steps[:-1]:  # every sub-step is checked for behaviour membership below
                assert all(x.behavior in own for x in extra.entered)
        else:
            t += item[1]
            step = m.tick(t)

        # Exactly one behaviour, always one of this kind's.
        assert isinstance(m.state, Behavior) and m.state in own
        assert all(s.behavior in own for s in step.entered)
        # Unsupported behaviours are published but never rested in.
        assert is_supported(m.state) or m.state in EXCEPTIONS
        # Only moving behaviours carry a path.
        snap = m.snapshot()
        if category_of(m.state) == Category.MOVING:
            assert len(snap.segment) >= 2
        else:
            assert len(snap.segment) == 0
        # A timed action is never left for motion before its time, unless an exception came first.
        if before in TIMED_ACTIONS and step.entered:
            first = step.entered[0].behavior
            duration = getattr(config, TIMED[before][0])
            if category_of(first) == Category.MOVING:
                assert t - since >= duration, f"left {before.name} after {t - since:.2f} s for {first.name}"
            assert first in EXCEPTIONS or category_of(first) != Category.MOVING or t - since >= duration
        # FAILED is permanent.
        failed = failed or m.state == B.FAILED
        assert not failed or m.state == B.FAILED
        # Health follows the behaviour; progress is bounded and monotone within a task.
        status = m.status()
        if m.state in EXCEPTIONS:
            assert status.health == health_of(m.state)
        else:
            assert status.health in (Health.OK, Health.DEGRADED)
        assert 0.0 <= status.task_progress <= 1.0
        if m.task is not None:  # the same assignment (a changed destination is a new one)
            if progress[0] is m.task:
                assert status.task_progress >= progress[1] - 1e-12
            progress = (m.task, status.task_progress)


@settings(max_examples=600, deadline=None)
@given(st.lists(inputs, min_size=1, max_size=60))
def test_biped_invariants_hold_for_any_input_sequence(sequence):
    run(AgentKind.BIPED, sequence)


@settings(max_examples=600, deadline=None)
@given(st.lists(inputs, min_size=1, max_size=60))
def test_uav_invariants_hold_for_any_input_sequence(sequence):
    run(AgentKind.UAV, sequence)


events = st.sampled_from([e for e in Event])


@settings(max_examples=600, deadline=None)
@given(st.sampled_from(list(AgentKind)), st.lists(st.tuples(events, st.sampled_from(range(len(PATHS)))), max_size=40))
def test_raw_events_never_leave_the_behaviour_set(kind, sequence):
    """Even events that no input would produce in that order keep the machine in a defined behaviour."""
    m = BehaviorMachine(kind, 0.0)
    own = behaviors_of(kind)
    for k, (event, path_index) in enumerate(sequence):
        payload = None
        if event in (Event.TASK_ASSIGNED,):
            payload = TaskSpec(f"t{path_index}", TaskKind(path_index % 4), [(1, 1, 3)], (2, 0, 0))
        elif event in (Event.PLAN_RECEIVED, Event.PLAN_EMPTY):
            payload = to_points(PATHS[path_index] if event == Event.PLAN_RECEIVED else [], 0.0)
            if event == Event.PLAN_RECEIVED and not len(payload):
                payload = to_points(PATHS[1], 0.0)
        was_failed = m.state == B.FAILED
        m.fire(event, payload, now=float(k))
        assert m.state in own
        assert not was_failed or m.state == B.FAILED
        if category_of(m.state) != Category.MOVING:
            assert len(m.snapshot().segment) == 0
