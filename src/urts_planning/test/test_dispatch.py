"""What the ground station sends each agent, without DDS: the issued route, UAV routes at their layers and goals,
the idle order, and only the orders that changed."""

import numpy as np

from urts_planning.core.allocator import AllocatorConfig, TaskAllocator
from urts_planning.core.deconfliction import LayerConfig
from urts_planning.core.dispatch import Dispatch
from urts_planning.core.tasks import Agent, AgentType, Task, TaskType

ALTITUDE = 10.0
LAYERS = LayerConfig(layer_spacing=2.0, min_separation=3.0)


def line(x0, x1, y, z=0.0):
    return np.array([[x, y, z] for x in np.linspace(x0, x1, 11)])


def station():
    """Two UAVs whose search routes cross, a biped on its route, and a biped with nothing to do."""
    allocator = TaskAllocator(AllocatorConfig())
    allocator.add_agent(Agent("/team_1/uav", AgentType.UAV, (0.0, 5.0, 10.0), speed=3.0))
    allocator.add_agent(Agent("/team_2/uav", AgentType.UAV, (10.0, -5.0, 10.0), speed=3.0))
    allocator.add_agent(Agent("/team_1/biped_2", AgentType.BIPED, (0.0, 30.0, 0.0), payload=1))
    allocator.add_agent(Agent("/team_1/biped_3", AgentType.BIPED, (50.0, 50.0, 0.0), payload=1))
    allocator.add_task(Task("east", TaskType.SEARCH, waypoints=line(0, 20, 5), required_type=AgentType.UAV, priority=1))
    north = np.column_stack([np.full(11, 10.0), np.linspace(-5.0, 15.0, 11), np.zeros(11)])
    allocator.add_task(Task("north", TaskType.SEARCH, waypoints=north, required_type=AgentType.UAV, priority=1))
    allocator.add_task(Task("walk", TaskType.SEARCH, waypoints=line(0, 20, 30), required_type=AgentType.BIPED))
    allocator.reassign()
    return allocator


def test_uavs_fly_their_routes_at_the_search_altitude_a_layer_apart_where_they_cross():
    allocator = station()
    orders = {o.agent: o for o in Dispatch(allocator, ALTITUDE, LAYERS).orders()}
    assert list(orders) == list(allocator.agents)
    heights = sorted(orders[name].waypoints[0, 2] for name in ("/team_1/uav", "/team_2/uav"))
    assert heights == [ALTITUDE, ALTITUDE + LAYERS.layer_spacing]
    for name in ("/team_1/uav", "/team_2/uav"):
        order = orders[name]
        assert np.array_equal(order.waypoints[:, :2], order.task.issued_waypoints()[:, :2])
        assert np.all(order.waypoints[:, 2] == order.waypoints[0, 2])
        assert np.array_equal(order.goal, order.task.goal)  # a search keeps its own goal
    walk = orders["/team_1/biped_2"]
    assert walk.task.id == "walk" and np.array_equal(walk.waypoints, walk.task.issued_waypoints())
    idle = orders["/team_1/biped_3"]
    assert idle.task is None and len(idle.waypoints) == 0 and idle.key == ("",)


def test_a_uav_goal_is_raised_with_its_layer_and_has_no_route():
    allocator = TaskAllocator(AllocatorConfig())
    allocator.add_agent(Agent("/team_1/uav", AgentType.UAV, (0.0, 0.0, 10.0), speed=3.0))
    allocator.add_task(Task("look", TaskType.CONFIRM, goal=(8.0, 3.0, 0.0), priority=5))
    allocator.reassign()
    (order,) = Dispatch(allocator, ALTITUDE, LAYERS).orders()
    assert order.task.id == "look" and len(order.waypoints) == 0 and np.array_equal(order.goal, (8.0, 3.0, ALTITUDE))


def test_only_changed_orders_are_sent_again():
    allocator = station()
    dispatch = Dispatch(allocator, ALTITUDE, LAYERS)
    assert [o.agent for o in dispatch.changed()] == list(allocator.agents)
    assert dispatch.changed() == []
    allocator.cancel("walk")
    allocator.reassign()
    assert [o.agent for o in dispatch.changed()] == ["/team_1/biped_2"]
    # a resumed search is a shorter route: told again
    task = allocator.tasks["east"]
    task.resume_from = 0.5
    assert [o.agent for o in dispatch.changed()] == [task.agent]
