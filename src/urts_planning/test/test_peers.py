"""The path planner's peers without DDS: who they are (the scenario's or the listed bipeds) and whom it yields to."""

import numpy as np

from urts_common.scenario import default_scenario_path, load_scenario
from urts_planning.core.peers import PeerConfig, Peers
from urts_planning.core.replanning import AgentPrediction


def test_peers_come_from_the_list_without_me_and_only_smaller_namespaces_are_yielded_to():
    me = "/team_1/biped_2"
    names = PeerConfig(other_agents=("", "/team_1/biped_1", me, "/team_1/biped_3")).names(me)
    assert names == ["/team_1/biped_1", "/team_1/biped_3"]
    assert PeerConfig().names(me) == []
    peers = Peers(me, stale_after=1.0)
    peers.hear("/team_1/biped_1", 10.0, np.array([1.0, 2.0, 0.3]), np.array([0.5, 0.0, 0.0]))
    peers.hear("/team_1/biped_3", 10.0, np.array([4.0, 2.0, 0.3]), np.array([0.5, 0.0, 0.0]))
    assert peers.yield_to(10.5) == [AgentPrediction("/team_1/biped_1", (1.0, 2.0), (0.5, 0.0))]
    # heard too long ago: where it was last seen, standing still
    assert peers.yield_to(11.5) == [AgentPrediction("/team_1/biped_1", (1.0, 2.0))]


def test_peers_from_a_scenario_are_its_other_bipeds():
    path = default_scenario_path()
    bipeds = [a.namespace for a in load_scenario(path).agents() if a.kind == "biped"]
    assert PeerConfig(scenario_file=path, other_agents=("/team_9/biped_9",)).names(bipeds[0]) == bipeds[1:]
