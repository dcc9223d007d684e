"""What the ground station tells each agent (Section II.A): its current task with the route issued for it, a UAV's
at its altitude layer (core.deconfliction, Assumption 2.4), sent again only when that changes (the topic is
latched: a late subscriber gets the last order anyway)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .allocator import TaskAllocator
from .deconfliction import LayerConfig, altitude_layers, apply_layers
from .tasks import AgentType, Task, TaskType


@dataclass(frozen=True)
class Order:
    """One agent's current task (None: stop) with the waypoints and goal issued for it.

    Attributes
    ----------
    agent : str
    task : Task or None
    waypoints : numpy.ndarray
        (N, 3) the route to follow; empty for a task with a goal only.
    goal : numpy.ndarray
        (3,)
    """

    agent: str
    task: Task | None
    waypoints: np.ndarray
    goal: np.ndarray

    @property
    def key(self) -> tuple:
        """What the agent must be told again when it changes: the task and its state, the route's length (a
        resumed search is shorter), the goal and the route's first height (another layer)."""
        if self.task is None:
            return ("",)  # no task has an empty id
        first_z = float(self.waypoints[0, 2]) if len(self.waypoints) else 0.0
        return (self.task.id, int(self.task.state), len(self.waypoints), *map(float, self.goal), first_z)


class Dispatch:
    """Each agent's order from the allocator's queues, and which of them changed since they were last sent.

    Parameters
    ----------
    allocator : TaskAllocator
    altitude : float
        The UAVs' search altitude (core.search_tasks.SearchConfig.uav_altitude), m.
    layers : LayerConfig
    """

    def __init__(self, allocator: TaskAllocator, altitude: float, layers: LayerConfig):
        self.allocator = allocator
        self.altitude = altitude
        self.layers = layers
        self.sent: dict[str, tuple] = {}  # agent -> key of the order last sent

    def uav_routes(self) -> dict[str, np.ndarray]:
        """Each UAV's current route at the search altitude, raised by its layer where routes cross.

        A route is compared from where its UAV is, so that the leg to its first waypoint is deconflicted too;
        a task with a goal only is a route of one point.
        """
        routes = {}
        for name, agent in self.allocator.agents.items():
            task = self.allocator.current_task(name)
            if agent.type != AgentType.UAV or task is None:
                continue
            route = task.issued_waypoints() if len(task.waypoints) else np.vstack([task.goal])
            route = np.array(route, dtype=float)
            route[:, 2] = self.altitude
            routes[name] = np.vstack([np.append(agent.position[:2], self.altitude), route])
        layers = altitude_layers(routes, self.layers.min_separation)
        return {name: route[1:] for name, route in apply_layers(routes, layers, self.layers.layer_spacing).items()}

    def orders(self) -> list[Order]:
        """Every agent's order, in the allocator's order of agents.

        A UAV flies its layered route; its goal is the route's end (raised with it) except for a search, whose
        goal stays the task's. Any other agent gets what is left of its task's route (``Task.issued_waypoints``).
        """
        routes = self.uav_routes()
        orders = []
        for name in self.allocator.agents:
            task = self.allocator.current_task(name)
            if task is None:
                orders.append(Order(name, None, np.zeros((0, 3)), np.zeros(3)))
            elif name in routes:
                route = routes[name]
                goal = route[-1] if task.type != TaskType.SEARCH else task.goal
                orders.append(Order(name, task, route if len(task.waypoints) else np.zeros((0, 3)), goal))
            else:
                orders.append(Order(name, task, task.issued_waypoints(), task.goal))
        return orders

    def changed(self) -> list[Order]:
        """The orders that differ from the ones last sent to their agents, counted as sent."""
        changed = [order for order in self.orders() if self.sent.get(order.agent) != order.key]
        self.sent.update((order.agent, order.key) for order in changed)
        return changed
