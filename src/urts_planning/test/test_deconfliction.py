import numpy as np

from urts_planning.core.deconfliction import altitude_layers, apply_layers, routes_conflict


def test_crossing_uav_routes_get_different_layers_and_disjoint_ones_share():
    east = np.array([[0.0, 5.0, 10.0], [20.0, 5.0, 10.0]])
    north = np.array([[10.0, 0.0, 10.0], [10.0, 20.0, 10.0]])
    far = np.array([[0.0, 50.0, 10.0], [20.0, 50.0, 10.0]])
    assert routes_conflict(east, north, 2.0) and not routes_conflict(east, far, 2.0)
    layers = altitude_layers({"a": east, "b": north, "c": far}, min_separation=2.0)
    assert layers["a"] != layers["b"] and layers["c"] == 0
    raised = apply_layers({"a": east, "b": north}, layers, layer_spacing=3.0)
    assert abs(raised["a"][0, 2] - raised["b"][0, 2]) == 3.0
    assert east[0, 2] == 10.0  # inputs untouched
