"""Named time profiles for disturbances and faults (paper eq. (10)-(11)).

One definition serves the sim bridge's fault injection and the controller's
standalone simulator, so a "smoothed square wave" means the same thing in
both. Every profile is smooth (C^1) except ``bias`` and ``ramp`` at their
start time, which are the textbook fault shapes; ``attack`` is the
false-data-injection window of a cyber-attack, with smooth edges.

A profile is a plain dict (as it appears in YAML):

    {kind: sine, amplitude: 0.5, frequency: 1.0, phase: 0.0, start: 0.0}
    {kind: bias, value: 0.2, start: 1.0}
    {kind: ramp, slope: 0.1, start: 1.0, stop: 5.0}
    {kind: square, amplitude: 0.5, period: 2.0, sharpness: 20.0, start: 0.0}
    {kind: attack, value: 1.0, start: 3.0, stop: 5.0, rise: 0.1}
    {kind: sum, terms: [ ...profiles... ]}
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

PROFILE_PARAMS: dict[str, dict[str, float]] = {
    "sine": {"amplitude": 1.0, "frequency": 1.0, "phase": 0.0, "offset": 0.0, "start": 0.0},
    "bias": {"value": 1.0, "start": 0.0},
    "ramp": {"slope": 1.0, "start": 0.0, "stop": math.inf},
    "square": {"amplitude": 1.0, "period": 2.0, "sharpness": 20.0, "offset": 0.0, "start": 0.0},
    "attack": {"value": 1.0, "start": 0.0, "stop": 1.0, "rise": 0.05},
}
KINDS = tuple(PROFILE_PARAMS) + ("sum",)


def _smooth_step(x: float) -> float:
    """0 -> 1 logistic step, C-infinity."""
    return 0.5 * (1.0 + math.tanh(x))


def validate_profile(spec: dict, where: str = "profile") -> None:
    """Raise ValueError naming ``where`` and the field if ``spec`` is malformed."""
    if not isinstance(spec, dict):
        raise ValueError(f"{where}: must be a mapping with a 'kind'")
    kind = spec.get("kind")
    if kind not in KINDS:
        raise ValueError(f"{where}.kind: unknown profile {kind!r}; expected one of {', '.join(KINDS)}")
    if kind == "sum":
        terms = spec.get("terms")
        if not isinstance(terms, list) or not terms:
            raise ValueError(f"{where}.terms: a sum needs a non-empty list of profiles")
        extra = set(spec) - {"kind", "terms"}
        if extra:
            raise ValueError(f"{where}.{sorted(extra)[0]}: unknown field for kind 'sum'")
        for i, term in enumerate(terms):
            validate_profile(term, f"{where}.terms[{i}]")
        return
    allowed = PROFILE_PARAMS[kind]
    for key, value in spec.items():
        if key == "kind":
            continue
        if key not in allowed:
            raise ValueError(f"{where}.{key}: unknown field for kind {kind!r} (allowed: {', '.join(allowed)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}.{key}: must be a number, got {value!r}")
    if kind == "square" and spec.get("period", allowed["period"]) <= 0:
        raise ValueError(f"{where}.period: must be positive")
    if kind == "attack":
        start = spec.get("start", allowed["start"])
        stop = spec.get("stop", allowed["stop"])
        if stop <= start:
            raise ValueError(f"{where}.stop: must be after start ({start})")
        if spec.get("rise", allowed["rise"]) <= 0:
            raise ValueError(f"{where}.rise: must be positive")


def make_profile(spec: dict) -> Callable[[float], float]:
    """Turn a validated profile spec into a scalar function of time t (s)."""
    validate_profile(spec)
    kind = spec["kind"]
    if kind == "sum":
        parts = [make_profile(term) for term in spec["terms"]]
        return lambda t: sum(part(t) for part in parts)
    p = {**PROFILE_PARAMS[kind], **{k: float(v) for k, v in spec.items() if k != "kind"}}
    start = p["start"]
    if kind == "sine":
        w = 2.0 * math.pi * p["frequency"]
        return lambda t: 0.0 if t < start else p["offset"] + p["amplitude"] * math.sin(w * (t - start) + p["phase"])
    if kind == "bias":
        return lambda t: p["value"] if t >= start else 0.0
    if kind == "ramp":
        return lambda t: p["slope"] * (min(t, p["stop"]) - start) if t >= start else 0.0
    if kind == "square":
        w = 2.0 * math.pi / p["period"]
        k = p["sharpness"]
        return lambda t: 0.0 if t < start else p["offset"] + p["amplitude"] * math.tanh(k * math.sin(w * (t - start)))
    # attack: a plateau with logistic edges of width ~rise
    s = 2.0 / p["rise"]
    return lambda t: p["value"] * (_smooth_step(s * (t - p["start"])) - _smooth_step(s * (t - p["stop"])))


def sample(spec: dict, times) -> np.ndarray:
    """The profile evaluated at each time in ``times``."""
    f = make_profile(spec)
    return np.array([f(float(t)) for t in np.asarray(times).ravel()])
