"""No drift (issue 10 item 2): a 12 m straight walk in the lockstep ends within 5 cm of its goal in the world.

    ./urts exec python bench/motion/long_walk.py [--length 12] [--configs corrected,open_loop] [--out
    out/long_walk.json]

Not a CI test (about 2-4 wall minutes per configuration on a shared 2-core machine). The real sim_bridge,
controllers and motion planner as processes over DDS (tests/biped_lockstep.py): the biped stands at (2, 3)
facing +x in a 16 x 6 m area, gets one WALKING decision along a straight path of ``--length`` m at 2.2 s, and
the pelvis pose is read from the odometry once the walk has ended (the pattern's end plus 1 s).

Configurations: ``corrected`` (the default motion planner: a drift correction every 1 s of walking,
core.walk_sequencer) and ``open_loop`` (``drift_check_every:=0``: the pattern played as planned from the
start). Per configuration: the final pelvis position's distance from the goal and its lateral part, the
heading error, the corrections made, and the sim and wall time.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))  # the one-biped lockstep harness

from biped_lockstep import run_biped, scenario  # noqa: E402

from urts_interfaces.msg import BehaviorState  # noqa: E402

START = np.array([2.0, 3.0])
DECIDED_AT = 2.2
CONFIGS = {"corrected": {}, "open_loop": {"drift_check_every": 0.0}}
#: sim s per m of the gait (0.229 m/s) plus the holds, transfers and stand-up: when to read the final pose
SECONDS_PER_M, FIXED_S = 1.0 / 0.2, 8.0


def walk(length: float, config: str, workdir: Path) -> dict:
    goal = START + [length, 0.0]
    until = round(DECIDED_AT + FIXED_S + SECONDS_PER_M * length, 1)
    world = scenario(size=(length + 4.0, 6.0), spawn=(*START.tolist(), 0.0), uav_spawn=(1.0, 5.5, 0.0))
    started = time.monotonic()
    got = run_biped(
        workdir,
        config,
        world,
        [(DECIDED_AT, BehaviorState.WALKING, [START.tolist(), goal.tolist()], 0.0)],
        until,
        timeout=1200.0,
        planner_params=CONFIGS[config],
    )
    wall = time.monotonic() - started
    planner_log = got["logs"][3]
    ends = [float(m) for m in re.findall(r"ends at ([0-9.]+) s", planner_log)]
    xy, yaw = got["track"][until][0][:2], got["track"][until][1]
    return {
        "config": config,
        "length_m": length,
        "goal": goal.tolist(),
        "final_xy": xy.tolist(),
        "error_m": float(np.linalg.norm(xy - goal)),
        "lateral_m": float(xy[1] - goal[1]),
        "heading_error_deg": float(np.degrees(yaw)),
        "corrections": planner_log.count("for drift correction ("),
        "walk_ends_s": ends[-1] if ends else None,
        "read_at_s": until,
        "wall_s": wall,
        "fell": bool(min(p[0][2] for p in got["track"].values()) < 0.18),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--length", type=float, default=12.0)
    parser.add_argument("--configs", default=",".join(CONFIGS))
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for config in args.configs.split(","):
            if config not in CONFIGS:
                print(f"long_walk: unknown configuration {config!r} (known: {', '.join(CONFIGS)})", file=sys.stderr)
                return 2
            print(f"[long_walk] {config}: {args.length:g} m ...", flush=True)
            r = walk(args.length, config, Path(tmp))
            results.append(r)
            print(
                f"[long_walk] {config}: final error {100 * r['error_m']:.1f} cm (lateral {100 * r['lateral_m']:+.1f} "
                "cm), "
                f"heading {r['heading_error_deg']:+.1f} deg, {r['corrections']} corrections, fell {r['fell']}, "
                f"walk ended at {r['walk_ends_s']} s, read at {r['read_at_s']} s, wall {r['wall_s']:.0f} s",
                flush=True,
            )
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
