"""Model build and compile time per bundled robot: built-in models against the Menagerie ones.

Per robot and model source:

* ``first``: the first ``model_spec(...)`` of the arm's scene in the process (and of the 2F-85
  for the iiwa 14 and the UR5e; for the Menagerie this reads the XML and the meshes) plus
  ``MjSpec.compile()`` of the arm scene with the gripper attached. MuJoCo keeps decoded mesh
  assets in a process-wide cache, so only the first Menagerie compile pays for them;
* ``again``: the same, median over ``--repeats`` later runs;
* ``robot``: the whole bundled setup, ``build_robot(name, None, model=...)`` (gripper
  attached, worktop, object pools for every built-in scenario, arm with IK, homing), median
  over ``--repeats`` runs after the first.

The package is imported and one built-in robot built before any timing, so import time
(about 1 s warm, much more on a first run without bytecode caches) is not counted.

    uv run python scripts/bench_model_build.py
    uv run python scripts/bench_model_build.py --robots franka --repeats 3
"""

from __future__ import annotations

import argparse
import logging
import statistics
import sys
import time

from mj_manipulator.apps.robots import build_robot
from mj_manipulator.grippers.robotiq import attach_robotiq_2f85
from mj_manipulator.world.menagerie import menagerie_available
from mj_manipulator.world.model_source import model_spec

#: Bundled robot -> (arm model folder, whether a 2F-85 is attached at ``attachment_site``).
ROBOTS = {
    "franka": ("franka_emika_panda", False),
    "iiwa14": ("kuka_iiwa_14", True),
    "ur5e": ("universal_robots_ur5e", True),
}


def median_s(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` in seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def compile_scene(name: str, model: str) -> None:
    """Load the arm scene (and gripper) from ``model`` and compile it."""
    folder, gripper = ROBOTS[name]
    spec = model_spec(folder, model)
    if gripper:
        attach_robotiq_2f85(spec, "attachment_site", model=model)
    spec.compile()


def main(argv: list[str] | None = None) -> int:
    """Time every robot on every available source and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", nargs="+", choices=list(ROBOTS), default=list(ROBOTS))
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    build_robot("franka", None, model="builtin")  # imports, scenario discovery
    print(f"seconds; again and robot: median of {args.repeats} runs")
    print(f"{'robot':<8} {'model':<10} {'first':>8} {'again':>8} {'robot':>8}")
    for name in args.robots:
        folder, gripper = ROBOTS[name]
        needed = [folder, "robotiq_2f85"] if gripper else [folder]
        for model in ("builtin", "menagerie"):
            if model == "menagerie" and not all(menagerie_available(n) for n in needed):
                print(f"{name:<8} {model:<10} {'unavailable':>8}")
                continue
            first = median_s(lambda n=name, m=model: compile_scene(n, m), 1)
            again = median_s(lambda n=name, m=model: compile_scene(n, m), args.repeats)
            build_robot(name, None, model=model)
            robot = median_s(lambda n=name, m=model: build_robot(n, None, model=m), args.repeats)
            print(f"{name:<8} {model:<10} {first:>8.3f} {again:>8.3f} {robot:>8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
