"""Soak (issue 10, "Must show: Soak"): each biped walks random OMPL routes on the default map in pybullet.

    ./urts exec python bench/motion/soak.py [--minutes 10] [--per-biped] [--seed 1]
        [--configs stabilized,open_loop] [--out out/soak.json] [--plot [out/soak.png]] [--scenario FILE]

Not a CI test. Wall time is about 0.9 s per walked sim s on one core of a shared 2-core machine: the 1-minute run
(``--minutes 1``, 155 sim s walked) took 140-150 s, the full soak (10 sim-minutes for each of the 2
configurations) about 20 min, twice that with ``--per-biped``.

Routes. From each biped's spawn in the scenario (default: src/urts_bringup/scenarios/default.yaml, the 20 x 20 m
area with its 3 obstacles; biped_2 at (3.0, 1.5, yaw 0), biped_3 at (1.5, 3.0, yaw pi/2)), a goal is drawn
uniformly among the free cells 2-10 m away (straight line) in the start's connected part of C_free, planned by
OMPL as the path_planner node does (the map rasterized like the sim's /map, robot radius 0.25 m, poses every
0.1 m), turned into a walk by plan_walk from feet standing at the start and facing the way the previous route
ended (the spawn yaw for the first), and run by the walking harness (src/urts_motion/test/walking_sim.py,
1 kHz physics, the joints' position servos, 10 ms control period). The next route starts at this route's
planned goal, whether it was reached or not. Routes are drawn until the biped's walked sim time reaches its
budget: half of ``--minutes`` each, or all of it each with ``--per-biped``. Route i of a biped is the same in
every configuration (seeded by ``--seed``; OMPL's sampler is seeded once, at the start).

Each route is a fresh pybullet world: the harness starts the robot from standing at the route's start, so
this soaks the walking (long sequences of random paths, turns and starts), not the carry-over of state (drift,
a disturbed stance) from one route to the next.

Configurations (``--configs``):
  stabilized  the integrated default: the balance stabilizer (urts_motion.core.stabilizer, default params) with
              its step adjustment (urts_motion.core.step_adjustment, a move applied one control period after
              its decision) on the reference and the H-infinity FTC (the controller node's biped servo design)
              as the servos' outer loop;
  open_loop   the same H-infinity outer loop without the stabilizer; the stabilizer still runs, observe-only
              (its output is discarded), so the DCM error is measured the same way.

Figures per configuration (and per biped): routes, distance (m: along the planned paths, the whole path for a
route walked to its end, up to the path's point nearest the pelvis for one that fell), walked sim s (all
simulated time, standing phases included), mean speed = distance / walking time (walking time: from the first
step's start to the last step's landing, or to the fall), falls (base under 0.18 m or tilt over 45 deg: the
route ends there), ZMP inside % (measured centre of pressure inside the support polygon, over all
single-support samples of all routes), max |DCM error| (mm, every 10 ms control period of every route; also
over the routes without a fall only), and the largest end error (pelvis to goal, routes without a fall).
``--out`` gets the per-route records (start, goal, OMPL path at full precision for replay, outcome, figures, pelvis
track at 10 Hz);
``--plot`` a top view of the routes walked on the map, coloured by configuration, falls marked.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src" / "urts_motion" / "test"))  # the walking harness

import ompl.util as ou  # noqa: E402
from walking_sim import CONTROL_PERIOD, StabilizedReference, servo_ftc_design, simulate_walk  # noqa: E402

from urts_common.scenario import default_scenario_path, load_scenario  # noqa: E402
from urts_control.core.servo_outer_loop import ServoOuterLoop  # noqa: E402
from urts_motion.core.footsteps import FootstepPlanningError  # noqa: E402
from urts_motion.core.stabilizer import BalanceStabilizer  # noqa: E402
from urts_motion.core.step_adjustment import StepAdjuster  # noqa: E402
from urts_motion.core.walking import WalkingModel, plan_walk, standing_feet  # noqa: E402
from urts_planning.core.occupancy import OccupancyGridMap  # noqa: E402
from urts_planning.core.planner import GridPlanner, PlannerConfig  # noqa: E402
from urts_sim_bridge.core.occupancy import rasterize  # noqa: E402

CONFIGS = ("stabilized", "open_loop")
#: The path planner node's defaults (robot radius 0.25 m, poses every 0.1 m).
PLANNER = PlannerConfig(robot_radius=0.25, path_resolution=0.1)
GOAL_RANGE = (2.0, 10.0)  # m, straight line from the route's start
PHYSICS_HZ = 1000.0
TRACK_EVERY = 100  # physics steps between the pelvis samples kept in the JSON (10 Hz)
FALL_HEIGHT = 0.18  # m, the harness's default fall test (with tilt > 45 deg)
COLOURS = {"stabilized": "tab:blue", "open_loop": "tab:orange"}


class ObservedReference(StabilizedReference):
    """The stabilizer run observe-only: its outputs (DCM error ...) are kept, the servos get q_ref unchanged.

    The harness adds ``targets(...) - q_ref`` to the reference, so returning q_ref applies nothing.
    """

    def targets(self, q_ref, q, orientation, base_position, zmp_world):
        super().targets(q_ref, q, orientation, base_position, zmp_world)
        return np.asarray(q_ref, float)


def default_map(scenario) -> OccupancyGridMap:
    """The area's grid as the sim publishes it on /map (sim_bridge World.occupancy_grid), as the planner reads it."""
    area = scenario.area
    grid = rasterize(area.size_x, area.size_y, area.map_resolution, [ob.footprint() for ob in scenario.obstacles])
    return OccupancyGridMap(grid.data, grid.resolution, grid.origin)


def draw_goal(planner: GridPlanner, rng, start) -> np.ndarray:
    """A free cell centre GOAL_RANGE away from ``start`` in its connected part of C_free."""
    validity = planner.validity
    xs, ys = validity.grid.cell_centres()
    d = np.hypot(xs - start[0], ys - start[1])
    wanted = (
        validity.valid_mask
        & (validity.components == validity.component_of(start))
        & (d >= GOAL_RANGE[0])
        & (d <= GOAL_RANGE[1])
    )
    i = rng.choice(np.flatnonzero(wanted.ravel()))
    return np.array([xs.ravel()[i], ys.ravel()[i]])


class Routes:
    """A biped's route sequence, planned when first needed and shared by every configuration."""

    def __init__(self, name, spawn, planner, model, rng):
        self.name, self.planner, self.model, self.rng = name, planner, model, rng
        self.routes = []
        self.skipped = []  # goals that got no OMPL path or no walk (with the reason)
        self._start = (np.array(spawn[:2], float), float(spawn[2]))

    def __getitem__(self, i):
        while len(self.routes) <= i:
            self.routes.append(self._next())
        return self.routes[i]

    def _next(self):
        start, yaw = self._start
        while True:
            goal = draw_goal(self.planner, self.rng, start)
            result = self.planner.plan(start, goal)
            if not result.ok or len(result.poses) < 2:
                self.skipped.append(
                    {"start": start.tolist(), "goal": goal.tolist(), "reason": f"OMPL: {result.message}"}
                )
                continue
            points = result.poses[:, :2]
            feet = standing_feet(start, yaw, self.model.params.footsteps.foot_spacing)
            try:
                pattern = plan_walk(self.model, points, start_feet=feet)
            except FootstepPlanningError as exc:
                self.skipped.append({"start": start.tolist(), "goal": goal.tolist(), "reason": f"footsteps: {exc}"})
                continue
            end_yaw = float(pattern.path.heading_at(pattern.path.length))
            self._start = (goal, end_yaw)  # the next route: standing at this goal, facing the way this one ends
            return {"start": [*start.tolist(), yaw], "goal": goal.tolist(), "points": points, "pattern": pattern}


def walk_route(route, config: str, design, model, robot) -> dict:
    """One route in a fresh pybullet world; the per-route record."""
    pattern = route["pattern"]
    observer = StabilizedReference if config == "stabilized" else ObservedReference
    stabilizer = observer(BalanceStabilizer.for_walking(model))
    omega = stabilizer.stabilizer.omega
    stepper = StepAdjuster(model, pattern, omega, delay=CONTROL_PERIOD) if config == "stabilized" else None
    started = time.perf_counter()
    rec = simulate_walk(
        pattern,
        robot=robot,
        physics_hz=PHYSICS_HZ,
        implicit=True,
        outer_loop=ServoOuterLoop(design, CONTROL_PERIOD),
        control_period=CONTROL_PERIOD,
        stabilizer=stabilizer,
        min_base_height=FALL_HEIGHT,
        stepper=stepper,
    )
    wall = time.perf_counter() - started
    steps = pattern.timeline.steps
    t_end = float(rec.t[-1])
    path = pattern.path
    distance = path.project(rec.base[-1, :2]) if rec.fell else path.length
    walking = (min(t_end, steps[-1].t_land) if rec.fell else steps[-1].t_land) - steps[0].t_start
    dcm = np.array([np.linalg.norm(out.dcm_error) for out in stabilizer.outputs])
    ss = rec.single_support
    return {
        "config": config,
        "landings_moved": len(stepper.moves) if stepper is not None else 0,
        "start": route["start"],
        "goal": route["goal"],
        "path": route["points"].tolist(),
        "path_length_m": path.length,
        "steps": len(steps),
        "ik_ok": bool(pattern.ik.ok),
        "fell": bool(rec.fell),
        "fell_at_s": t_end if rec.fell else None,
        "sim_s": len(rec.t) / PHYSICS_HZ,
        "walking_s": max(walking, 0.0),
        "distance_m": float(distance),
        "end_error_m": None if rec.fell else float(np.linalg.norm(rec.base[-1, :2] - route["goal"])),
        "single_support_samples": int(ss.sum()),
        "zmp_inside_samples": int(rec.zmp_inside[ss].sum()),
        "max_dcm_error_mm": 1e3 * float(dcm.max()) if dcm.size else None,
        "max_tilt_deg": float(np.degrees(rec.tilt.max())),
        "min_base_z_m": float(rec.base[:, 2].min()),
        "wall_s": wall,
        "track": np.round(rec.base[::TRACK_EVERY, :2], 3).tolist() + [np.round(rec.base[-1, :2], 3).tolist()],
    }


def soak_biped(routes: Routes, config: str, budget: float, design, model, robot, progress) -> list:
    """Routes until the walked sim time reaches ``budget`` (s)."""
    records, sim = [], 0.0
    while sim < budget:
        i = len(records)
        record = walk_route(routes[i], config, design, model, robot)
        record.update(biped=routes.name, index=i)
        records.append(record)
        sim += record["sim_s"]
        outcome = (
            f"FELL at {record['fell_at_s']:.1f} s"
            if record["fell"]
            else f"walked (end error {100 * record['end_error_m']:.1f} cm)"
        )
        progress(
            f"{config} {routes.name} route {i}: {record['path_length_m']:.2f} m, {record['sim_s']:.1f} sim s "
            f"(total {sim:.1f} / {budget:.0f} s), {outcome}, wall {record['wall_s']:.0f} s"
        )
    return records


def summarize(records: list) -> dict:
    ss = sum(r["single_support_samples"] for r in records)
    walking = sum(r["walking_s"] for r in records)
    distance = sum(r["distance_m"] for r in records)
    dcm = [r["max_dcm_error_mm"] for r in records if r["max_dcm_error_mm"] is not None]
    dcm_standing = [r["max_dcm_error_mm"] for r in records if r["max_dcm_error_mm"] is not None and not r["fell"]]
    ends = [r["end_error_m"] for r in records if r["end_error_m"] is not None]
    return {
        "routes": len(records),
        "distance_m": distance,
        "sim_s": sum(r["sim_s"] for r in records),
        "walking_s": walking,
        "mean_speed_mps": distance / walking if walking > 0 else float("nan"),
        "falls": sum(r["fell"] for r in records),
        "landings_moved": sum(r["landings_moved"] for r in records),
        "ik_problems": sum(not r["ik_ok"] for r in records),
        "zmp_inside_pct": 100.0 * sum(r["zmp_inside_samples"] for r in records) / ss if ss else float("nan"),
        "max_dcm_error_mm": max(dcm, default=float("nan")),
        "max_dcm_error_no_fall_mm": max(dcm_standing, default=float("nan")),
        "max_end_error_cm": 100.0 * max(ends, default=float("nan")),
        "wall_s": sum(r["wall_s"] for r in records),
    }


def _json_safe(value):
    """NaN and inf as null (strict JSON)."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def print_tables(summaries: dict) -> None:
    head = (
        f"{'':9s} {'routes':>6s} {'dist m':>8s} {'sim s':>7s} {'walk s':>7s} {'m/s':>6s} {'falls':>5s} "
        f"{'ZMP in %':>8s} {'max|DCM| mm':>11s} {'(no fall)':>9s} {'end cm':>7s} {'moved':>5s} {'wall s':>7s}"
    )
    for config, rows in summaries.items():
        print(
            f"\n{config}"
            + (
                " (stabilizer observe-only for the DCM error)"
                if config == "open_loop"
                else " (stabilizer with step adjustment + H-infinity outer loop)"
            )
        )
        print(head)
        for name, s in rows.items():
            print(
                f"{name:9s} {s['routes']:6d} {s['distance_m']:8.1f} {s['sim_s']:7.1f} {s['walking_s']:7.1f} "
                f"{s['mean_speed_mps']:6.3f} {s['falls']:5d} {s['zmp_inside_pct']:8.2f} {s['max_dcm_error_mm']:11.1f} "
                f"{s['max_dcm_error_no_fall_mm']:9.1f} {s['max_end_error_cm']:7.1f} {s['landings_moved']:5d} "
                f"{s['wall_s']:7.0f}"
            )


def plot(path: Path, scenario, records: list) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not available: no plot", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(8, 8))
    area = scenario.area
    ax.plot([0, area.size_x, area.size_x, 0, 0], [0, 0, area.size_y, area.size_y, 0], "k-", lw=1)
    for ob in scenario.obstacles:
        ax.fill(*np.array(ob.footprint()).T, color="0.6")
    labelled = set()
    for r in records:
        track = np.array(r["track"])
        label = r["config"] if r["config"] not in labelled else None
        labelled.add(r["config"])
        ax.plot(track[:, 0], track[:, 1], "-", color=COLOURS.get(r["config"], "k"), lw=0.8, alpha=0.7, label=label)
        ax.plot(*r["goal"], ".", color="0.3", ms=3)
        if r["fell"]:
            ax.plot(*track[-1], "x", color="red", ms=9, mew=2, label="fall" if "fall" not in labelled else None)
            labelled.add("fall")
    for agent in scenario.agents():
        if agent.kind == "biped":
            ax.plot(agent.spawn[0], agent.spawn[1], "k^", ms=8)
            ax.annotate(agent.namespace.rsplit("/", 1)[-1], agent.spawn[:2], textcoords="offset points", xytext=(5, 5))
    ax.set_aspect("equal")
    ax.set_xlim(-0.5, area.size_x + 0.5)
    ax.set_ylim(-0.5, area.size_y + 0.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Soak: random OMPL routes (each a fresh pybullet world from standing)")
    ax.legend(loc="upper right")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="walked sim minutes per configuration (default 10)")
    ap.add_argument("--per-biped", action="store_true", help="the full --minutes for each biped (default: half each)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated, of " + ", ".join(CONFIGS))
    ap.add_argument("--scenario", default=default_scenario_path())
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "soak.json")
    ap.add_argument(
        "--plot",
        type=Path,
        nargs="?",
        const=ROOT / "out" / "soak.png",
        default=None,
        help="write a top view of the routes (default path out/soak.png)",
    )
    args = ap.parse_args(argv)
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    unknown = sorted(set(configs) - set(CONFIGS))
    if unknown:
        ap.error(f"unknown configuration(s) {unknown}; choose from {list(CONFIGS)}")

    def progress(line):
        print(line, file=sys.stderr, flush=True)

    started = time.perf_counter()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(args.seed + 1)  # OMPL's sampler: effective only before any planner has run in this process
    ou.setLogLevel(ou.LOG_WARN)
    scenario = load_scenario(args.scenario)
    planner = GridPlanner.for_map(default_map(scenario), PLANNER)
    design = servo_ftc_design()
    bipeds = [a for a in scenario.agents() if a.kind == "biped"]
    budget = 60.0 * args.minutes / (1 if args.per_biped else len(bipeds))
    progress(
        f"soak: {', '.join(configs)}; {len(bipeds)} bipeds, {budget:.0f} walked sim s each per configuration, "
        f"seed {args.seed}; each route is a fresh pybullet world, the robot starting from standing"
    )
    sequences = []
    for k, agent in enumerate(bipeds):
        model = WalkingModel(robot=agent.params)
        rng = np.random.default_rng([args.seed, k])
        sequences.append((agent, model, Routes(agent.namespace.rsplit("/", 1)[-1], agent.spawn, planner, model, rng)))
    records, summaries = [], {}
    for config in configs:
        mine = []
        summaries[config] = {}
        for agent, model, routes in sequences:
            walked = soak_biped(routes, config, budget, design, model, agent.params, progress)
            summaries[config][routes.name] = summarize(walked)
            mine += walked
        summaries[config]["all"] = summarize(mine)
        records += mine
    wall = time.perf_counter() - started

    print(
        f"Soak on {Path(args.scenario).name}, seed {args.seed}: {budget:.0f} walked sim s per biped and configuration. "
        "Each route is a fresh pybullet world (the robot starts from standing at the route's start)."
    )
    print_tables(summaries)
    skipped = {routes.name: routes.skipped for _, _, routes in sequences}
    for name, goals in skipped.items():
        for goal in goals:
            print(f"{name}: goal {np.round(goal['goal'], 2).tolist()} skipped ({goal['reason']})")
    print(f"\nwall time {wall:.0f} s")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            _json_safe(
                {
                    "command": " ".join(["bench/motion/soak.py"] + (sys.argv[1:] if argv is None else list(argv))),
                    "scenario": str(args.scenario),
                    "seed": args.seed,
                    "minutes": args.minutes,
                    "per_biped": args.per_biped,
                    "budget_per_biped_s": budget,
                    "note": "each route is a fresh pybullet world, the robot starting from standing",
                    "summary": summaries,
                    "skipped_goals": skipped,
                    "wall_s": wall,
                    "routes": records,
                }
            ),
            indent=1,
        )
    )
    print(f"records: {args.out}")
    if args.plot is not None:
        plot(args.plot, scenario, records)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
