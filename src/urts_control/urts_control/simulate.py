"""Standalone tracking simulator (no ROS): ``python -m urts_control.simulate SPEC.yaml --out DIR``.

Integrates the nonlinear agent model M_p(x) x'' + H_p(x, x') + d1(t) = u_p
(eq. (10)) with solve_ivp between control instants, in closed loop with the
discrete controller of core/controller.py (command held over each period),
and writes ``metrics.json`` and PNG plots to DIR. ``metrics.json`` carries,
beside tracking and fault-estimation figures, the design's attenuation: rho,
the continuous and the sampled (at the control period) H-infinity norms, each
also from the fault derivatives and from the measurement noise alone
(core/sampled_data.py), of the loop that reads int x from a sensor; beside
them, the modes of the loop whose int x is built from the measured velocity
(core/velocity_integral.py), as the node and, by default, this simulator
build it.

The plant is the rigid body: for the UAV, u_p = [R(Theta) e3 F; tau] with the
body-rate rotational dynamics (agents.UavModel "rigid_body"), whatever model
reading the controller uses; for the biped, the fixed-base legs from the
URDF. ``plant`` parameters may differ from the controller's ``model`` to
add model error. Sensor faults f2(t) are added to the measured position or
velocity (eq. (10), y = C x + d2); the measured yaw is wrapped to [-pi, pi).

Spec (YAML; checked whole before anything runs, by urts_common.validation as
the mission scenario is: every problem at once, one 'file: field: reason' line
each, exit code 2):

    agent: uav | biped
    duration: 10.0                      # s
    model: {preset: default, overrides: {}}     # the controller's model (robots.py)
    plant: {preset: default, overrides: {}}     # the simulated vehicle; default = model
    controller:
      mode: ftc | baseline
      period: 0.01                      # control period (s)
      feedforward: estimated | reference
      rotational_model: rigid_body | paper       # UAV only
      attitude_bandwidth: 25.0                   # UAV only (rad/s)
      fault_model: {p1: 3, p2: 3, h: 0.01, C0: [[1,0,0],[0,1,0],[0,0,1]]}
      synthesis: {method: full | decomposed, solver: CLARABEL, rho: minimise | <number>,
                  weights: given | bandwidth_rule,   # bandwidth_rule: Q1, R, observer_decay_rate from
                                                     # core/design_rule.py (the model and the period); leave them out
                  Q1: {int_e: w|[w per DOF], e: .., de: ..}, Q2: w, R: w|[w per DOF],
                  measurement_noise: 0.01,       # sigma of the noise channel that bounds L
                  observer_decay_rate: 0}        # beta: every observer pole left of -beta (0: no bound)
    reference:                          # UAV
      {kind: helix, center: [0,0,1], radius: 1.0, period: 10.0, climb_rate: 0.1, yaw0: 0.0, yaw_rate: 0.3}
    reference:                          # biped
      {kind: joint_sine, offset: [12], amplitude: a|[12], frequency: f|[12], phase: p|[12]}
    disturbance: {<dof>: <profile>}     # d1 of eq. (10), input units (N, N m); profiles: urts_common.signals
    sensor_faults: [{signal: position | velocity, dof: <dof>, profile: <profile>}]
    integral_measurement: velocity | position | sensor
        # velocity (default): int x from the measured velocity, as the node builds it (core/velocity_integral.py);
        # position: the controller integrates the measured error (the node's integral_source: position);
        # sensor: a fault-free sensor measures int x, the paper's idealisation in eq. (9)
    initial_error: {position: {<dof>: value}, velocity: {<dof>: value}}
    settling_band: {<dof>: value}       # |e| band for the settling time (default 0.05)
    steady_after: 2.0                   # s; "steady" metrics use t >= steady_after
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml
from scipy.integrate import solve_ivp

from urts_common.frames import rotation_from_euler, wrap_angle
from urts_common.robots import BIPED_PRESETS, QUADROTOR_PRESETS, override_ok, with_overrides
from urts_common.signals import make_profile, validate_profile
from urts_common.validation import FieldReader, ValidationError, join, short

from .core.agents import BIPED_JOINT_NAMES, ROTATIONAL_MODELS, UAV_DOF_NAMES, BipedModel, UavModel
from .core.augmented_system import sensor_fault_channels
from .core.controller import FEEDFORWARDS, JointTrackingController, UavTrackingController
from .core.design import MODES, SYNTHESIS_METHODS, DesignSpec, check_sampled_loop, design_gains
from .core.design_rule import bandwidth_weights, model_stiffness
from .core.sampled_data import certify_design
from .core.velocity_integral import (
    DEPLOYED_INTEGRAL_SOURCE,
    INTEGRAL_SOURCES,
    VelocityIntegralSensor,
    certify_velocity_integral,
)

AGENTS = ("uav", "biped")
SIGNALS = ("position", "velocity")
#: the node's integral sources, and the paper's fault-free int x sensor, which only a simulator has
INTEGRAL_MEASUREMENTS = INTEGRAL_SOURCES + ("sensor",)


class SpecError(ValidationError):
    """Every problem of one spec: ``SpecError(path, [(field, reason), ...])``; ``str()`` is one 'file: field: reason'
    line each (urts_common.validation)."""


# ------------------------------------------------------------------ spec


@dataclass
class SimulationSpec:
    agent: str
    duration: float
    model_params: object
    plant_params: object
    mode: str
    period: float
    feedforward: str
    rotational_model: str
    attitude_bandwidth: float
    design: DesignSpec
    reference: dict
    disturbance: dict  # dof index -> profile spec
    sensor_faults: list  # (signal, dof index, profile spec)
    sensor_fault_estimates: tuple  # per sensor fault, its channel in the controller's f2 estimate; () for baseline
    initial_position_error: np.ndarray
    initial_velocity_error: np.ndarray
    settling_band: np.ndarray
    steady_after: float
    integral_measurement: str = DEPLOYED_INTEGRAL_SOURCE

    @property
    def dof_names(self) -> tuple:
        return UAV_DOF_NAMES if self.agent == "uav" else BIPED_JOINT_NAMES

    @property
    def sensor_fault_labels(self) -> list:
        return _sensor_fault_labels(self.sensor_faults, self.dof_names)


def _sensor_fault_labels(faults, dofs) -> list:
    """``<signal>.<dof>`` of each (signal, dof index, profile), as metrics.json and the node name sensor faults."""
    return [f"{signal}.{dofs[dof]}" for signal, dof, _ in faults]


#: The top-level fields of a spec.
SPEC_FIELDS = (
    "agent",
    "duration",
    "model",
    "plant",
    "controller",
    "reference",
    "disturbance",
    "sensor_faults",
    "initial_error",
    "settling_band",
    "steady_after",
    "integral_measurement",
)
CONTROLLER_FIELDS = (
    "mode",
    "period",
    "feedforward",
    "rotational_model",
    "attitude_bandwidth",
    "fault_model",
    "synthesis",
)
SYNTHESIS_FIELDS = ("method", "solver", "rho", "weights", "Q1", "Q2", "R", "measurement_noise", "observer_decay_rate")
#: ``synthesis.weights``: Q1, R and the observer decay rate as given, or from core/design_rule.py's rule
WEIGHT_SOURCES = ("given", "bandwidth_rule")
#: The fields the bandwidth rule sets, which a spec using it must leave out
RULE_FIELDS = ("Q1", "R", "observer_decay_rate")
#: Per agent, the DOFs that are the outer loop of a cascade (the UAV's position, realised through its attitude)
OUTER_DOFS = {"uav": (0, 1, 2), "biped": ()}
#: Each agent's reference: its fields and their defaults (a biped's per-DOF ones a number for every joint or a list).
REFERENCE_DEFAULTS = {
    "uav": {
        "kind": "helix",
        "center": [0.0, 0.0, 1.0],
        "radius": 1.0,
        "period": 10.0,
        "climb_rate": 0.1,
        "yaw0": 0.0,
        "yaw_rate": 0.3,
    },
    "biped": {"kind": "joint_sine", "offset": 0.0, "amplitude": 0.2, "frequency": 0.5, "phase": 0.0},
}
IDENTITY_C0 = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]


def _per_dof(r: FieldReader, node, key: str, field: str, n: int, default: float) -> list | None:
    """One number for every DOF, or a list of ``n`` (one per DOF)."""
    if isinstance(r.get(node, key, field, default), list):
        values = r.vector(node, key, field, n)
    else:
        value = r.number(node, key, field, default)
        values = None if value is None else [value] * n
    return None if values is None else list(values)


def _params(r: FieldReader, top: dict, key: str, presets: dict):
    """``model`` or ``plant``: a robots.py preset with some of its fields overridden."""
    node = r.section(top, key, "", ("preset", "overrides"), default={})
    preset = r.string(node, "preset", key, default="default", choices=tuple(presets))
    if preset is None:
        return None
    base = presets[preset]
    before = len(r.problems)
    overrides = r.section(node, "overrides", key, tuple(base.__dataclass_fields__), default={})
    for name, value in (overrides or {}).items():
        if name in base.__dataclass_fields__:
            override_ok(r, f"{key}.overrides.{name}", name, value, getattr(base, name))
    if overrides is None or len(r.problems) > before:
        return None
    return with_overrides(base, overrides)


def _dof_values(r: FieldReader, top: dict | None, key: str, field: str, dofs: tuple, positive=False) -> dict:
    """``{dof index: number}`` of a mapping of DOF names to numbers (absent: empty)."""
    node = r.section(top, key, field, dofs, default={})
    values = {}
    for name in node or {}:
        if name in dofs:
            value = r.number(node, name, join(field, key), positive=positive)
            if value is not None:
                values[dofs.index(name)] = value
    return values


def _reference(r: FieldReader, top: dict, agent: str, n: int) -> dict:
    defaults = REFERENCE_DEFAULTS[agent]
    node = r.section(top, "reference", "", tuple(defaults))
    ref = {"kind": r.choice(node, "kind", "reference", (defaults["kind"],))}
    if agent == "uav":
        center = r.vector(node, "center", "reference", 3, default=defaults["center"])
        ref["center"] = None if center is None else list(center)
        for key in ("radius", "period", "climb_rate", "yaw0", "yaw_rate"):
            ref[key] = r.number(node, key, "reference", default=defaults[key], positive=key == "period")
    else:
        for key in ("offset", "amplitude", "frequency", "phase"):
            ref[key] = _per_dof(r, node, key, "reference", n, defaults[key])
    return ref


def _sensor_faults(r: FieldReader, top: dict, dofs: tuple) -> list | None:
    """(signal, dof index, profile) of each sensor fault; None if one has a problem."""
    faults, ok = [], True
    for i, item in enumerate(r.sequence(top, "sensor_faults", "", default=[])):
        field = f"sensor_faults[{i}]"
        item = r.mapping(item, field, ("signal", "dof", "profile"))
        signal = r.choice(item, "signal", field, SIGNALS)
        dof = r.get(item, "dof", field)
        if dof is not None and dof not in dofs:
            r.problem(f"{field}.dof", f"unknown DOF {short(dof)} (DOFs: {', '.join(dofs)})")
            dof = None
        profile = r.get(item, "profile", field)
        if profile is not None and not r.checked(validate_profile, profile, f"{field}.profile"):
            profile = None
        if signal is None or dof is None or profile is None:
            ok = False
        else:
            faults.append((signal, dofs.index(dof), profile))
    return faults if ok else None


def parse_spec(raw: dict, source: str = "<spec>") -> SimulationSpec:
    """Validate a parsed spec (module docstring) whole.

    Parameters
    ----------
    raw : dict
        The spec as ``yaml.safe_load`` reads it.
    source : str
        The file it came from, the first part of every problem's line.

    Returns
    -------
    SimulationSpec

    Raises
    ------
    SpecError
        Listing every problem, one ``file: field: reason`` line each. With an unknown ``agent``, the fields whose
        meaning depends on it (DOF names, presets, the reference) are not checked.
    """
    r = FieldReader()
    top = r.mapping(raw, "", SPEC_FIELDS)
    if top is None:
        r.raise_problems(SpecError, source)
    agent = r.choice(top, "agent", "", AGENTS)
    duration = r.number(top, "duration", "", default=10.0, positive=True)
    steady_after = r.number(top, "steady_after", "", default=2.0)
    integral_measurement = r.choice(
        top, "integral_measurement", "", INTEGRAL_MEASUREMENTS, default=SimulationSpec.integral_measurement
    )

    ctrl = r.section(top, "controller", "", CONTROLLER_FIELDS, default={})
    mode = r.choice(ctrl, "mode", "controller", MODES, default="ftc")
    period = r.number(ctrl, "period", "controller", default=0.01, positive=True)
    feedforward = r.choice(ctrl, "feedforward", "controller", FEEDFORWARDS, default="estimated")
    rotational_model = r.choice(ctrl, "rotational_model", "controller", ROTATIONAL_MODELS, default="rigid_body")
    attitude_bandwidth = r.number(ctrl, "attitude_bandwidth", "controller", default=25.0, positive=True)
    fm = r.section(ctrl, "fault_model", "controller", ("p1", "p2", "h", "C0"), default={})
    fm_field = "controller.fault_model"
    C0 = r.matrix(fm, "C0", fm_field, 3, default=IDENTITY_C0)
    p1 = r.integer(fm, "p1", fm_field, default=3, minimum=2)
    p2 = r.integer(fm, "p2", fm_field, default=3, minimum=2)
    h = r.number(fm, "h", fm_field, default=0.01, positive=True)
    syn = r.section(ctrl, "synthesis", "controller", SYNTHESIS_FIELDS, default={})
    syn_field = "controller.synthesis"
    method = r.choice(syn, "method", syn_field, SYNTHESIS_METHODS, default="full")
    minimise = r.get(syn, "rho", syn_field, default="minimise") == "minimise"
    rho = None if minimise else r.number(syn, "rho", syn_field, positive=True)
    solver = r.string(syn, "solver", syn_field, default="CLARABEL")
    q2 = r.number(syn, "Q2", syn_field, default=DesignSpec.q2, positive=True)
    noise = r.number(syn, "measurement_noise", syn_field, default=DesignSpec.measurement_noise, positive=True)
    decay = r.number(syn, "observer_decay_rate", syn_field, default=DesignSpec.observer_decay_rate, nonnegative=True)
    weight_source = r.choice(syn, "weights", syn_field, WEIGHT_SOURCES, default=WEIGHT_SOURCES[0])
    if weight_source == "bandwidth_rule":
        for key in RULE_FIELDS:
            if isinstance(syn, dict) and key in syn:
                r.problem(f"{syn_field}.{key}", "set by weights: bandwidth_rule (core/design_rule.py); leave it out")

    if agent is None:  # DOF names, presets and the reference mean nothing without an agent
        r.raise_problems(SpecError, source)
    dofs = UAV_DOF_NAMES if agent == "uav" else BIPED_JOINT_NAMES
    n = len(dofs)
    presets = QUADROTOR_PRESETS if agent == "uav" else BIPED_PRESETS
    model_params = _params(r, top, "model", presets)
    plant_params = model_params if top.get("plant") is None else _params(r, top, "plant", presets)
    reference = _reference(r, top, agent, n)
    q1_node = r.section(syn, "Q1", syn_field, ("int_e", "e", "de"), default={})
    q1 = [_per_dof(r, q1_node, state, f"{syn_field}.Q1", n, 1.0) for state in ("int_e", "e", "de")]
    weights_r = _per_dof(r, syn, "R", syn_field, n, 1.0)

    disturbance_node = r.section(top, "disturbance", "", dofs, default={})
    disturbance = {}
    for name, profile in (disturbance_node or {}).items():
        if name in dofs and r.checked(validate_profile, profile, f"disturbance.{name}"):
            disturbance[dofs.index(name)] = profile
    faults = _sensor_faults(r, top, dofs)
    rows = estimates = ()
    if faults is not None and C0 is not None:
        try:
            rows, estimates = sensor_fault_channels(_sensor_fault_labels(faults, dofs), dofs, C0)
        except ValueError as exc:
            r.problem("sensor_faults", str(exc))
    initial = r.section(top, "initial_error", "", SIGNALS, default={})
    initial_error = {}
    for signal in SIGNALS:
        initial_error[signal] = np.zeros(n)
        for i, value in _dof_values(r, initial, signal, "initial_error", dofs).items():
            initial_error[signal][i] = value
    band = np.full(n, 0.05)
    for i, value in _dof_values(r, top, "settling_band", "", dofs, positive=True).items():
        band[i] = value
    r.raise_problems(SpecError, source)

    q1 = tuple(w for state in q1 for w in state)
    weights_r = tuple(weights_r)
    if weight_source == "bandwidth_rule":
        rule = _rule_weights(agent, model_params, reference, period, n)
        q1, weights_r, decay = rule.q1, rule.r, rule.observer_decay_rate
    design = DesignSpec(
        n_dof=n,
        mode=mode,
        C0=C0,
        p1=p1,
        p2=p2,
        h=h,
        sensor_fault_rows=rows,
        q1=q1,
        q2=q2,
        r=weights_r,
        rho=rho,
        method=method,
        solver=solver,
        measurement_noise=noise,
        observer_decay_rate=decay,
    )
    return SimulationSpec(
        agent=agent,
        duration=duration,
        model_params=model_params,
        plant_params=plant_params,
        mode=mode,
        period=period,
        feedforward=feedforward,
        rotational_model=rotational_model,
        attitude_bandwidth=attitude_bandwidth,
        design=design,
        reference=reference,
        disturbance=disturbance,
        sensor_faults=faults,
        sensor_fault_estimates=estimates if mode == "ftc" else (),
        initial_position_error=initial_error["position"],
        initial_velocity_error=initial_error["velocity"],
        settling_band=band,
        steady_after=steady_after,
        integral_measurement=integral_measurement,
    )


def _rule_weights(agent: str, model_params, reference: dict, period: float, n: int):
    """core/design_rule.py's weights for this agent: its model's stiffness at the reference's start, its cascade."""
    model = UavModel(model_params) if agent == "uav" else BipedModel(model_params)
    x0, _ = _initial_reference(SimpleNamespace(agent=agent, reference=reference))
    return bandwidth_weights(period, n, OUTER_DOFS[agent], model_stiffness(model, x0))


def load_spec(path: str | Path, mode: str | None = None) -> SimulationSpec:
    """Read and validate a YAML spec; ``mode`` overrides controller.mode (same faults, other controller).

    Raises
    ------
    SpecError
        The file cannot be read or is not YAML, or (parse_spec) every problem of the spec.
    """
    source = str(path)
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise SpecError(source, [("", f"cannot read YAML: {exc}")]) from None
    if mode is not None and isinstance(raw, dict) and isinstance(raw.get("controller") or {}, dict):
        raw = {**raw, "controller": {**(raw.get("controller") or {}), "mode": mode}}
    return parse_spec(raw, source)


# ------------------------------------------------------------------ references


def reference_at(spec: SimulationSpec, t: float):
    """(r, r', r'') of the tracked DOFs: UAV [x y z yaw] (roll/pitch come from the controller), biped q."""
    ref = spec.reference
    if spec.agent == "uav":
        w = 2.0 * math.pi / ref["period"]
        radius, cx, cy, cz = ref["radius"], *ref["center"]
        c, s = math.cos(w * t), math.sin(w * t)
        position = np.array([cx + radius * c, cy + radius * s, cz + ref["climb_rate"] * t])
        velocity = np.array([-radius * w * s, radius * w * c, ref["climb_rate"]])
        acceleration = np.array([-radius * w * w * c, -radius * w * w * s, 0.0])
        yaw = ref["yaw0"] + ref["yaw_rate"] * t
        return position, velocity, acceleration, yaw, ref["yaw_rate"], 0.0
    w = 2.0 * math.pi * np.asarray(ref["frequency"])
    phase = w * t + np.asarray(ref["phase"])
    amplitude = np.asarray(ref["amplitude"])
    return (
        np.asarray(ref["offset"]) + amplitude * np.sin(phase),
        amplitude * w * np.cos(phase),
        -amplitude * w * w * np.sin(phase),
    )


# ------------------------------------------------------------------ closed loop


def build_controller(spec: SimulationSpec, use_cache: bool = True):
    design = design_gains(spec.design, use_cache=use_cache)
    radius = check_sampled_loop(design, spec.period)
    if spec.agent == "uav":
        model = UavModel(spec.model_params, spec.rotational_model)
        controller = UavTrackingController(model, design, spec.period, spec.feedforward, spec.attitude_bandwidth)
    else:
        model = BipedModel(spec.model_params)
        controller = JointTrackingController(
            model, design, spec.period, spec.model_params.joint_effort * 2, spec.feedforward
        )
    return controller, design, radius


def simulate(spec: SimulationSpec, use_cache: bool = True) -> dict:
    """Run the closed loop; return the time histories (arrays) and the design.

    Column j of ``f2`` (the injected sensor fault) and of ``f2_hat`` (its estimate) is ``spec.sensor_faults[j]``,
    whatever order the controller stacks its fault channels in. ``x_measured``, ``xd_measured`` and
    ``int_x_measured`` are what the controller was given (int x NaN where it integrates the error itself).
    """
    controller, design, radius = build_controller(spec, use_cache)
    n = len(spec.dof_names)
    if spec.agent == "uav":
        plant = UavModel(spec.plant_params, "rigid_body")
    else:
        plant = BipedModel(spec.plant_params)
    disturbance = {i: make_profile(p) for i, p in spec.disturbance.items()}
    faults = [(signal, dof, make_profile(p)) for signal, dof, p in spec.sensor_faults]

    def d1(t):
        out = np.zeros(n)
        for i, f in disturbance.items():
            out[i] = f(t)
        return out

    def f2(t):
        position, velocity = np.zeros(n), np.zeros(n)
        for signal, dof, f in faults:
            (position if signal == "position" else velocity)[dof] += f(t)
        return position, velocity

    def actuation(x, command):
        if spec.agent == "uav":
            return np.concatenate((rotation_from_euler(x[3], x[4], x[5])[:, 2] * command[0], command[1:]))
        return command

    def plant_acceleration(t, x, xd, command):
        return np.linalg.solve(plant.mass_matrix(x), actuation(x, command) - plant.bias_forces(x, xd) - d1(t))

    def dynamics(t, state, command):
        x, xd = state[:n], state[n : 2 * n]
        return np.concatenate((xd, plant_acceleration(t, x, xd, command), x))  # the last block is int x

    def lumped_disturbance(t, x, xd, command):
        """d1 as the controller's model sees it: u - M_c x'' - H_c (injected d1 plus model error)."""
        model = controller.model
        xdd = plant_acceleration(t, x, xd, command)
        return actuation(x, command) - model.mass_matrix(x) @ xdd - model.bias_forces(x, xd)

    x0, xd0 = _initial_reference(spec)
    state = np.concatenate((x0 + spec.initial_position_error, xd0 + spec.initial_velocity_error, np.zeros(n)))
    velocity_integral = VelocityIntegralSensor()

    def measured_integral(t, state, x_m, xd_m):
        """int x as the controller receives it; None: the controller integrates the measured error itself."""
        if spec.integral_measurement == "sensor":
            return state[2 * n :]
        if spec.integral_measurement == "velocity":
            return velocity_integral.update(t, x_m, xd_m)
        return None

    steps = int(round(spec.duration / spec.period))
    log = {
        k: []
        for k in (
            "t",
            "x",
            "xd",
            "x_measured",
            "xd_measured",
            "int_x_measured",
            "r",
            "rd",
            "x_e",
            "command",
            "d1",
            "d1_lumped",
            "d1_hat",
            "f2",
            "f2_hat",
            "step_s",
            "saturated",
            "residual",
        )
    }
    for k in range(steps + 1):
        t = k * spec.period
        x, xd = state[:n], state[n : 2 * n]
        fault_position, fault_velocity = f2(t)
        x_m, xd_m = x + fault_position, xd + fault_velocity
        if spec.agent == "uav":
            x_m[5] = wrap_angle(x_m[5])  # as a quaternion carries it
        started = time.perf_counter()
        integral = measured_integral(t, state, x_m, xd_m)
        if spec.agent == "uav":
            position, velocity, acceleration, yaw, yaw_rate, yaw_acc = reference_at(spec, t)
            out = controller.step(x_m, xd_m, position, velocity, acceleration, yaw, yaw_rate, yaw_acc, integral)
        else:
            out = controller.step(x_m, xd_m, *reference_at(spec, t), integral)
        log["step_s"].append(time.perf_counter() - started)
        true_fault = np.array(
            [fault_position[dof] if signal == "position" else fault_velocity[dof] for signal, dof, _ in faults]
        )
        for key, value in (
            ("t", t),
            ("x", x.copy()),
            ("xd", xd.copy()),
            ("x_measured", x_m),
            ("xd_measured", xd_m),
            ("int_x_measured", np.full(n, np.nan) if integral is None else integral.copy()),
            ("r", out.reference),
            ("rd", out.reference_rate),
            ("x_e", out.state_estimate),
            ("command", out.command),
            ("d1", d1(t)),
            ("d1_lumped", lumped_disturbance(t, x, xd, out.command)),
            ("d1_hat", out.actuator_fault),
            ("f2", true_fault),
            ("f2_hat", out.sensor_fault[list(spec.sensor_fault_estimates)]),
            ("saturated", out.saturated),
            ("residual", out.residual),
        ):
            log[key].append(value)
        if k == steps:
            break
        sol = solve_ivp(dynamics, (t, t + spec.period), state, args=(out.command,), rtol=1e-7, atol=1e-9)
        if not sol.success:
            raise RuntimeError(f"plant integration failed at t = {t:.3f}: {sol.message}")
        state = sol.y[:, -1]
        if not np.all(np.isfinite(state)) or np.max(np.abs(state[:n])) > 1e4:
            raise RuntimeError(f"the closed loop diverged at t = {t:.3f} s")
    history = {k: np.array(v) for k, v in log.items()}
    history["design"], history["sampled_radius"] = design, radius
    return history


def _initial_reference(spec):
    if spec.agent == "uav":
        position, velocity, _, yaw, yaw_rate, _ = reference_at(spec, 0.0)
        return np.array([*position, 0.0, 0.0, yaw]), np.array([*velocity, 0.0, 0.0, yaw_rate])
    q, qd, _ = reference_at(spec, 0.0)
    return q, qd


# ------------------------------------------------------------------ metrics and plots


def _rms(values, axis=0):
    return np.sqrt(np.mean(np.square(values), axis=axis)) if len(values) else np.full(np.shape(values)[1:], np.nan)


def _max(values) -> float:
    """Largest value, NaN for an empty window (a run shorter than steady_after)."""
    return float(np.max(values)) if len(values) else float("nan")


def metrics(spec: SimulationSpec, history: dict) -> dict:
    t = history["t"]
    error = history["x"] - history["r"]
    if spec.agent == "uav":
        error[:, 5] = wrap_angle(error[:, 5])
    steady = t >= spec.steady_after
    outside = np.abs(error) > spec.settling_band
    settling = [
        float(t[np.flatnonzero(outside[:, i])[-1]] + spec.period) if outside[:, i].any() else 0.0
        for i in range(error.shape[1])
    ]
    tracked = slice(0, 3) if spec.agent == "uav" else slice(None)
    design = history["design"]
    names = spec.dof_names
    disturbed = sorted(set(range(len(names))) & set(spec.disturbance)) or list(range(len(names)))
    step_ms = history["step_s"] * 1e3
    result = {
        "agent": spec.agent,
        "mode": spec.mode,
        "integral_measurement": spec.integral_measurement,
        "duration_s": spec.duration,
        "period_s": spec.period,
        "steady_after_s": spec.steady_after,
        "tracked_dofs": list(names[tracked]),
        "tracking_rms": float(_rms(np.linalg.norm(error[:, tracked], axis=1))),
        "tracking_rms_steady": float(_rms(np.linalg.norm(error[steady][:, tracked], axis=1))),
        "tracking_max_steady": _max(np.linalg.norm(error[steady][:, tracked], axis=1)),
        "settling_time_s": max(settling[i] for i in range(len(names))[tracked]),
        "per_dof": {
            name: {
                "rms": float(_rms(error[:, i])),
                "rms_steady": float(_rms(error[steady, i])),
                "max": float(np.max(np.abs(error[:, i]))),
                "max_steady": _max(np.abs(error[steady, i])),
                "settling_time_s": settling[i],
                "settling_band": float(spec.settling_band[i]),
            }
            for i, name in enumerate(names)
        },
        # against the lumped d1 (injected plus model error, what F1 models); the injected one alone for scale
        "actuator_fault_estimation_rms_steady": {
            names[i]: float(_rms(history["d1_lumped"][steady, i] - history["d1_hat"][steady, i])) for i in disturbed
        }
        if spec.mode == "ftc"
        else {},
        "actuator_fault_rms": {names[i]: float(_rms(history["d1"][steady, i])) for i in disturbed},
        "lumped_actuator_fault_rms": {names[i]: float(_rms(history["d1_lumped"][steady, i])) for i in disturbed},
        "sensor_fault_estimation_rms_steady": {
            label: float(_rms(history["f2"][steady, j] - history["f2_hat"][steady, j]))
            for j, label in enumerate(spec.sensor_fault_labels)
        }
        if spec.mode == "ftc"
        else {},
        "sensor_fault_rms": {
            label: float(_rms(history["f2"][steady, j])) for j, label in enumerate(spec.sensor_fault_labels)
        },
        "control_effort_rms": [float(v) for v in _rms(history["command"])],
        "saturated_fraction": float(np.mean(np.any(history["saturated"], axis=1))),
        "rho": design.rho,
        "verified_hinf_norm": design.hinf_norm,
        "synthesis_time_s": design.synthesis_time_s,
        "synthesis_method": design.method,
        "solver": design.solver,
        "gains_from_cache": design.from_cache,
        "sampled_loop_spectral_radius": history["sampled_radius"],
        # rho and the norms beside it, from the fault derivatives and the noise apart, continuous and at the period,
        # for the loop that reads int x from a sensor (eq. (9)); with the integral from velocity the sampled loop
        # keeps a mode on the unit circle per DOF, so no finite norm certifies it
        "attenuation": {
            **certify_design(spec.design, design, spec.period).as_dict(),
            "velocity_integral_loop": certify_velocity_integral(spec.design, design, spec.period),
        },
        "controller_step_ms": {"median": float(np.median(step_ms)), "p95": float(np.percentile(step_ms, 95))},
    }
    return result


def write_plots(spec: SimulationSpec, history: dict, out: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = spec.dof_names
    t = history["t"]
    written = []
    n = len(names)
    columns = 3 if spec.agent == "uav" else 4
    rows = math.ceil(n / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 2.4 * rows), sharex=True, squeeze=False)
    for i, name in enumerate(names):
        ax = axes.flat[i]
        ax.plot(t, history["r"][:, i], "k--", lw=1, label="reference r")
        ax.plot(t, history["x"][:, i], "C0", lw=1.2, label="state x")
        ax.plot(t, history["x_e"][:, i], "C1", lw=0.8, alpha=0.8, label="estimate r + e_hat")
        _title(ax, name)
    axes.flat[0].legend(fontsize=7)
    written.append(_save(fig, f"{spec.agent} {spec.mode}: reference vs state vs estimate", out / "tracking.png"))

    ftc = spec.mode == "ftc"
    channels = [
        (f"d1 {names[i]}", history["d1"][:, i], history["d1_lumped"][:, i], history["d1_hat"][:, i] if ftc else None)
        for i in sorted(spec.disturbance)
    ]
    channels += [
        (f"f2 {label}", history["f2"][:, j], None, history["f2_hat"][:, j] if ftc else None)
        for j, label in enumerate(spec.sensor_fault_labels)
    ]
    if channels:
        fig, axes = plt.subplots(len(channels), 1, figsize=(8, 2.2 * len(channels)), sharex=True, squeeze=False)
        for ax, (label, true, lumped, estimate) in zip(axes.flat, channels):
            ax.plot(t, true, "k", lw=1.2, label="injected")
            if lumped is not None:
                ax.plot(t, lumped, "C7", lw=1, label="lumped (injected + model error)")
            if estimate is not None:
                ax.plot(t, estimate, "C3--", lw=1, label="estimate")
            _title(ax, label)
        axes.flat[0].legend(fontsize=7)
        written.append(_save(fig, f"{spec.agent} {spec.mode}: faults vs estimates", out / "faults.png"))

    command = history["command"]
    labels = ("thrust F (N)", "tau_x (N m)", "tau_y (N m)", "tau_z (N m)") if spec.agent == "uav" else names
    columns = 2 if spec.agent == "uav" else 4
    rows = math.ceil(command.shape[1] / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 2.2 * rows), sharex=True, squeeze=False)
    for i in range(command.shape[1]):
        axes.flat[i].plot(t, command[:, i], "C2", lw=1)
        _title(axes.flat[i], labels[i])
    written.append(_save(fig, f"{spec.agent} {spec.mode}: control inputs", out / "inputs.png"))
    return written


def _title(ax, title: str) -> None:
    """One panel's title and tick labels, in the size every plot of the simulator uses."""
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)


def _save(fig, title: str, path: Path) -> str:
    """Title ``fig``, write it to ``path`` and let it go; the path, as written."""
    import matplotlib.pyplot as plt

    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return str(path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m urts_control.simulate", description=__doc__.split("\n")[0])
    parser.add_argument("spec", help="simulation spec (YAML)")
    parser.add_argument("--out", required=True, help="output directory for metrics.json and plots")
    parser.add_argument("--controller", choices=MODES, help="override controller.mode (same faults, other controller)")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument("--no-cache", action="store_true", help="synthesise even if cached gains exist")
    args = parser.parse_args(argv)
    try:
        spec = load_spec(args.spec, args.controller)
    except SpecError as exc:  # every problem of the spec, one 'file: field: reason' line each
        print(f"error: invalid spec, nothing simulated:\n{exc}", file=sys.stderr)
        return 2
    try:
        history = simulate(spec, use_cache=not args.no_cache)
    except ValueError as exc:  # unobservable spec, infeasible synthesis, too long a period
        print(f"error: {args.spec}: controller: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = metrics(spec, history)
    if not args.no_plots:
        result["plots"] = write_plots(spec, history, out)
    (out / "metrics.json").write_text(json.dumps(result, indent=2))
    print(
        json.dumps(
            {
                k: result[k]
                for k in ("mode", "tracking_rms", "tracking_rms_steady", "settling_time_s", "rho", "verified_hinf_norm")
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
