"""The viewer's marker descriptions (issue 11, item 5), without DDS."""

import math

import numpy as np

from urts_bringup import viewer_markers as vm


def test_victims_are_red_until_served_then_green_each_with_its_label():
    specs = vm.victim_markers({"v1": ((5.0, 4.0, 0.0), False), "v2": ((1.0, 2.0, 0.0), True)})
    spheres = {s.text or s.id: s for s in specs if s.kind == vm.SPHERE}
    labels = {s.text: s for s in specs if s.kind == vm.TEXT}
    assert len(spheres) == 2 and set(labels) == {"v1", "v2 (served)"}
    assert labels["v1"].color == vm.FOUND and labels["v2 (served)"].color == vm.SERVED
    assert len({(s.ns, s.id) for s in specs}) == len(specs)  # unique ids, or a viewer overwrites them


def test_team_areas_are_closed_loops_and_footsteps_oriented_soles_per_biped():
    (loop,) = vm.team_area_markers([(0.0, 10.0, 0.0, 20.0)])
    assert loop.kind == vm.LINE_STRIP and loop.points[0] == loop.points[-1] and len(loop.points) == 5
    assert {p[:2] for p in loop.points} == {(0.0, 0.0), (10.0, 0.0), (10.0, 20.0), (0.0, 20.0)}
    feet = vm.footstep_markers(
        "/team_1/biped_2", np.array([[1.0, 0.05, 0.0], [1.1, -0.05, math.pi / 2]]), (0.13, 0.075)
    )
    assert [f.ns for f in feet] == ["footsteps/team_1/biped_2"] * 2 and [f.id for f in feet] == [0, 1]
    assert feet[1].yaw == math.pi / 2 and feet[1].scale[:2] == (0.13, 0.075)


def test_agent_labels_float_above_each_agent_with_its_behaviour():
    (label,) = vm.agent_labels({"/team_1/uav": ((2.0, 2.0, 5.0), "FLYING")})
    assert label.text == "team_1/uav: FLYING" and label.position == (2.0, 2.0, 5.0 + vm.LABEL_HEIGHT)
