"""The deployed controller's configuration: its parameters, their defaults, and the design spec they give.

ROS-free, so that the node (urts_control.node, which declares these as its parameters), the standalone runs and
the pybullet harnesses build the same controller from the same values. The spec is paper Section IV's design:
eq. (9)'s measured rows C0, the fault smoothing windows of eqs. (12)-(14), the weights of performance index (20)
and the solver of the LMIs (25)-(29).
"""

from __future__ import annotations

from dataclasses import dataclass

from urts_common.parameters import Range, parameter
from urts_common.robots import BIPED_JOINT_NAMES
from urts_common.scenario import ScenarioError, default_scenario_path, load_scenario
from urts_common.topics import parse_namespace

from .agents import UAV_DOF_NAMES, BipedModel, UavModel
from .augmented_system import sensor_fault_channels
from .control_loops import ServoLoop, TorqueJointLoop, UavLoop
from .controller import JointTrackingController, UavTrackingController
from .design import DesignSpec, GainDesign, check_sampled_loop, design_gains
from .servo_outer_loop import ServoOuterLoop
from .velocity_integral import DEPLOYED_INTEGRAL_SOURCE, INTEGRAL_SOURCES, VelocityIntegralSensor

UAV_DEFAULT_SENSOR_FAULTS = ("position.x", "position.y", "position.z")

#: Q1, R weights per agent kind, per DOF (UAV [x y z roll pitch yaw]: the attitude loop must be faster than the
#: position loop); the values of the standalone runs, src/urts_control/specs/*.yaml.
DEFAULT_WEIGHTS = {
    "uav": {
        "q1_int_e": (1.0, 1.0, 1.0, 10.0, 10.0, 10.0),
        "q1_e": (10.0, 10.0, 10.0, 100.0, 100.0, 100.0),
        "q1_de": (1.0,),
        "r": (0.1,),
    },
    "biped": {"q1_int_e": (10.0,), "q1_e": (100.0,), "q1_de": (1.0,), "r": (0.1,)},
}


class ControllerConfigError(ValueError):
    """The parameters describe a controller that cannot work; the message names the parameter and the cause."""


@dataclass(frozen=True)
class ControllerTarget:
    """Which agent a controller is for: the parameters read before the design's, whose defaults are its kind's.

    Attributes
    ----------
    scenario_file : str
        The scenario the sim runs (the agent's model, the control period, the watchdog); empty for the default.
    agent_kind : str
        uav or biped; empty for the kind the namespace names (:meth:`kind`).
    """

    scenario_file: str = parameter(
        "", "scenario YAML the sim runs (model parameters, control period, watchdog); empty: the built-in default"
    )
    agent_kind: str = parameter("", "uav | biped; empty: from the namespace")

    def kind(self, namespace: str) -> str:
        """The agent's kind: ``agent_kind``, or the namespace's (/team_<j>/uav, /team_<j>/biped_<i>)."""
        kind = self.agent_kind
        if not kind:
            try:
                kind = parse_namespace(namespace)[2]
            except ValueError as exc:
                raise ControllerConfigError(f"agent_kind: empty and {exc}") from exc
        if kind not in ("uav", "biped"):
            raise ControllerConfigError(f"agent_kind: must be uav or biped, got {kind!r}")
        return kind

    def scenario_agent(self, namespace: str, kind: str):
        """(AgentSpec, Physics, Control) of ``namespace``, an agent of ``kind``, in the scenario the sim runs."""
        path = self.scenario_file or default_scenario_path()
        try:
            scenario = load_scenario(path)
            agent = scenario.agent(namespace)
        except ScenarioError as exc:
            raise ControllerConfigError(f"scenario_file: {exc}") from exc
        except (KeyError, ValueError) as exc:
            raise ControllerConfigError(f"scenario_file: {path} has no agent {namespace!r}") from exc
        if agent.kind != kind:
            raise ControllerConfigError(
                f"agent_kind: {kind} controller for {namespace}, which the scenario has as a {agent.kind}"
            )
        return agent, scenario.physics, scenario.control


@dataclass(frozen=True)
class ControllerParams:
    """The deployed controller's design and how it runs (read-only parameters: they fix the gains at start-up).

    Each field's ``doc`` is its parameter's description. The Q1 and R weights (``q1_int_e``, ``q1_e``, ``q1_de``,
    ``r``; one value: every DOF's, or input's) have no default for both kinds: None here, the kind's
    :data:`DEFAULT_WEIGHTS` in :meth:`for_kind`, whose values the node declares.
    """

    mode: str = parameter("ftc", "ftc (fault-tolerant, eqs. (16)-(18)) | baseline (same controller without F1, F2)")
    feedforward: str = parameter("estimated", "M, H of eq. (21) at x_e = r + e_hat (estimated) or at r (reference)")
    rotational_model: str = parameter(
        "rigid_body", "UAV attitude dynamics for eq. (21): rigid_body | paper (eq. (3) literally)"
    )
    attitude_bandwidth: float = parameter(
        25.0, "rad/s, UAV roll/pitch command filter (Section IV.C)", Range(1.0, 200.0)
    )
    p1: int = parameter(3, "actuator fault smoothing window, eqs. (12)-(14)", Range(1, 8, integer=True))
    p2: int = parameter(3, "sensor fault smoothing window", Range(1, 8, integer=True))
    h: float = parameter(0.01, "s, finite-difference grid of the fault model, eq. (12)", Range(1e-4, 10.0))
    sensor_faults: tuple[str, ...] = parameter(
        ("",),
        "measurement rows with a fault channel, <integral|position|velocity>.<dof>, e.g. "
        "position.z; ['none'] for none; [''] = the agent's default (UAV: position.x, position.y, "
        "position.z; biped: none)",
    )
    q1_int_e: tuple[float, ...] | None = parameter(None, "Q1 weight on int e per DOF (one value: every DOF)")
    q1_e: tuple[float, ...] | None = parameter(None, "Q1 weight on e per DOF")
    q1_de: tuple[float, ...] | None = parameter(None, "Q1 weight on e' per DOF")
    q2: float = parameter(DesignSpec.q2, "Q2 = q2 I on the estimation error", Range(1e-9, 1e9))
    r: tuple[float, ...] | None = parameter(None, "R weight per input (one value: every input)")
    rho: float = parameter(0.0, "attenuation level of eq. (20); 0: minimise", Range(0.0, 1e9))
    measurement_noise: float = parameter(
        DesignSpec.measurement_noise,
        "sigma of the noise channel y = C x + sigma eta that bounds the observer gain; "
        "smaller: faster fault estimates, larger L",
        Range(1e-6, 1.0),
    )
    observer_decay_rate: float = parameter(
        DesignSpec.observer_decay_rate,
        "1/s, every observer pole left of -this (an LMI region); 0: no bound",
        Range(0.0, 1e3),
    )
    synthesis_method: str = parameter(
        "decomposed", "decomposed (eq. (29), Remark 5: n small LMIs) | full (one LMI on the whole system)"
    )
    solver: str = parameter("CLARABEL", "cvxpy SDP solver")
    servo_outer_loop: bool = parameter(
        True,
        "servo-actuated biped: run the H-infinity FTC (mode) as the outer loop of the joint "
        "servos (core.servo_outer_loop) on the stabilized reference; false: send the "
        "(stabilized) reference itself",
    )
    stabilizer: bool = parameter(
        True,
        "servo-actuated biped: balance stabilizer (urts_motion.core.stabilizer: DCM tracking with "
        "ZMP feedback on the stance ankle) on the reference, from the measured joints, pelvis "
        "attitude (odom) and centre of pressure (contact)",
    )
    step_adjustment: bool = parameter(
        True,
        "servo-actuated biped with the stabilizer: ask the motion planner to move a landing when the DCM "
        "error predicted at it is more than the stance sole absorbs (urts_motion.core.step_adjustment), "
        "and answer no later period before its reply",
    )
    reference_lockstep: bool = parameter(
        False,
        "servo-actuated biped: answer t_k only once the latest reference reaches t_k + T. "
        "With a motion planner whose windows are final (urts_motion.core.walk_sequencer; "
        "the launcher sets this) the sim never runs past a reference still being planned",
    )
    status_period: float = parameter(
        0.1,
        "sim s between the controller_status and fault_estimate messages (the command answers every "
        "period; a status at every one costs each process it reaches a wake-up per period); at most "
        "the control period: every period",
        Range(0.0, 60.0),
    )
    integral_source: str = parameter(
        DEPLOYED_INTEGRAL_SOURCE,
        "the int x row of eq. (9): velocity (twice-integrated velocity measurement, independent of "
        "position-sensor faults) | position (integrated measured position, a constant position bias "
        "is then only seen while it changes)",
    )

    @classmethod
    def for_kind(cls, kind: str, **changes) -> ControllerParams:
        """The defaults for ``kind`` (uav | biped), its weights included, with ``changes``."""
        return cls(**{**DEFAULT_WEIGHTS[kind], **changes})


#: y = [int e; e] without e': the servoed joints' measured velocities jump at every foot contact, and an
#: observer that trusts them drives the outer loop's correction with them (bench/motion/walk_servo_ftc.py).
SERVO_MEASUREMENTS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
ALL_MEASUREMENTS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def design_spec(kind: str, parameters: ControllerParams, C0=ALL_MEASUREMENTS):
    """(DesignSpec, sensor-fault channel names in x_bar order) from the node's parameter values (no ROS needed).

    ``C0``: the measured rows of [int e; e; e'] (eq. (26)).
    """
    dof_names = UAV_DOF_NAMES if kind == "uav" else BIPED_JOINT_NAMES
    n = len(dof_names)

    def per_dof(name):
        values = [float(v) for v in getattr(parameters, name)]
        if len(values) == 1:
            return values * n
        if len(values) != n:
            raise ControllerConfigError(f"{name}: needs 1 or {n} values, got {len(values)}")
        return values

    faults = [f for f in parameters.sensor_faults if f and f != "none"]
    if list(parameters.sensor_faults) == [""] and kind == "uav":
        faults = list(UAV_DEFAULT_SENSOR_FAULTS)
    mode = parameters.mode
    try:
        rows, estimate_index = sensor_fault_channels(faults, dof_names, C0)
    except ValueError as exc:
        raise ControllerConfigError(f"sensor_faults: {exc}") from exc
    rho = float(parameters.rho)
    try:
        spec = DesignSpec(
            n_dof=n,
            mode=mode,
            C0=C0,
            p1=int(parameters.p1),
            p2=int(parameters.p2),
            h=float(parameters.h),
            sensor_fault_rows=rows if mode == "ftc" else (),
            q1=tuple(per_dof("q1_int_e") + per_dof("q1_e") + per_dof("q1_de")),
            q2=float(parameters.q2),
            r=tuple(per_dof("r")),
            rho=rho if rho > 0 else None,
            method=parameters.synthesis_method,
            solver=parameters.solver,
            measurement_noise=float(parameters.measurement_noise),
            observer_decay_rate=float(parameters.observer_decay_rate),
        )
    except ValueError as exc:
        raise ControllerConfigError(str(exc)) from exc
    channels = tuple(label for _, label in sorted(zip(estimate_index, faults))) if mode == "ftc" else ()
    return spec, channels


@dataclass
class DeployedLoop:
    """The controller the parameters describe: its per-period loop (core.control_loops), its design (None for a
    servo biped without the FTC) and the names of its sensor-fault estimates."""

    loop: UavLoop | TorqueJointLoop | ServoLoop
    design: GainDesign | None = None
    sensor_channels: tuple = ()


def build_loop(
    kind: str, parameters: ControllerParams, agent, period: float, servo: bool, balance=None, landing_watch=None
) -> DeployedLoop:
    """The deployed loop of ``agent`` (a scenario AgentSpec) from the node's parameter values: the gains solved or
    loaded from the cache (core.design) and checked at the control ``period``; ``servo``: a biped on position
    servos, with ``balance`` its stabilizer or None and ``landing_watch`` its step adjustment or None. Raises
    ControllerConfigError naming the cause."""
    mode = parameters.mode
    if servo and not parameters.servo_outer_loop:
        return DeployedLoop(ServoLoop(period, mode, balance, landing_watch=landing_watch))
    if parameters.integral_source not in INTEGRAL_SOURCES:
        raise ControllerConfigError(
            f"integral_source: must be one of {INTEGRAL_SOURCES}, got {parameters.integral_source!r}"
        )
    integral_sensor = VelocityIntegralSensor() if parameters.integral_source == "velocity" else None
    spec, channels = design_spec(kind, parameters, SERVO_MEASUREMENTS if servo else ALL_MEASUREMENTS)
    try:
        design = design_gains(spec)
        check_sampled_loop(design, period)
        if kind == "uav":
            controller = UavTrackingController(
                UavModel(agent.params, parameters.rotational_model),
                design,
                period,
                parameters.feedforward,
                float(parameters.attitude_bandwidth),
            )
            return DeployedLoop(UavLoop(controller, mode, integral_sensor), design, channels)
        if servo:
            loop = ServoLoop(period, mode, balance, ServoOuterLoop(design, period), landing_watch)
            return DeployedLoop(loop, design, channels)
        controller = JointTrackingController(
            BipedModel(agent.params), design, period, agent.params.joint_effort * 2, parameters.feedforward
        )
        return DeployedLoop(TorqueJointLoop(controller, mode, integral_sensor), design, channels)
    except (ValueError, RuntimeError) as exc:  # RuntimeError: core.verification.SynthesisVerificationError
        raise ControllerConfigError(f"{agent.namespace}: controller design: {exc}") from exc
