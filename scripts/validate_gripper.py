"""Validate a parallel-jaw gripper's declared constants and grasp templates on its bare model.

    uv run python scripts/validate_gripper.py --gripper franka
    uv run python scripts/validate_gripper.py --all --samples 50 --seed 0
    uv run python scripts/validate_gripper.py --gripper franka --move-site 0.002  # try a fix

Prints one report per gripper (see ``mj_manipulator.apps.gripper_validation``) ending in
``RESULT: PASS ✓ — …`` or ``RESULT: FAIL ✗ — …``. The registry holds the Menagerie grippers
(``franka``, ``robotiq_2f85``) and the built-in ones (``franka_builtin``,
``robotiq_2f85_builtin``). Exit code: 0 when every gripper passes, 1 when one fails (or the
model of the ``--gripper`` asked for cannot be loaded), 2 for bad arguments. ``--all`` reports
a Menagerie gripper whose model is unavailable here as not validated instead of failing, as
long as it validated at least one gripper.

To check a new gripper, add a ``GripperSetup`` (spec loader, mount body, grasp-site pose, hand
type, pad bodies, open joint positions) to the registry in
``mj_manipulator.apps.gripper_validation`` and run this script with its name, or pass your
own setup to ``validate_gripper`` from Python.
The trial options (``--move-site``, ``--finger-length``, ``--max-aperture``) try a suggested fix
before you edit any code.
"""

from __future__ import annotations

import argparse
import sys

from mj_manipulator.apps.gripper_validation import (
    GripperSetup,
    get_gripper_setup,
    gripper_setups,
    validate_gripper,
)
from mj_manipulator.world.menagerie import MenagerieNotFoundError
from mj_manipulator.world.objects import object_types

EXIT_PASS, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options (argparse exits with code 2 on malformed ones)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--gripper", help=f"one of: {', '.join(gripper_setups())}")
    which.add_argument("--all", action="store_true", help="validate every registered gripper")
    parser.add_argument("--samples", type=int, default=50, help="samples per template")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample generators")
    parser.add_argument(
        "--objects",
        nargs="+",
        metavar="NAME",
        help="catalog objects to sweep (default: every graspable one)",
    )
    trial = parser.add_argument_group("try a change before editing the code")
    trial.add_argument(
        "--move-site",
        type=float,
        default=0.0,
        metavar="M",
        help="move the grasp site this many metres forward along the approach",
    )
    trial.add_argument("--finger-length", type=float, metavar="M", help="override FINGER_LENGTH")
    trial.add_argument("--max-aperture", type=float, metavar="M", help="override MAX_APERTURE")
    return parser.parse_args(argv)


def trial_setup(name: str, args: argparse.Namespace) -> GripperSetup:
    """The registered setup of ``name`` with the command line's trial changes applied."""
    setup = get_gripper_setup(name)
    if args.move_site:
        setup = setup.with_site_moved(args.move_site)
    overrides = {}
    if args.finger_length is not None:
        overrides["finger_length"] = args.finger_length
    if args.max_aperture is not None:
        overrides["max_aperture"] = args.max_aperture
    return setup.with_hand_overrides(**overrides) if overrides else setup


def trial_description(args: argparse.Namespace) -> str:
    """Human description of the command line's trial changes."""
    parts = []
    if args.move_site:
        parts.append(f"grasp site moved {args.move_site * 1e3:+.1f} mm along the approach")
    if args.finger_length is not None:
        parts.append(f"FINGER_LENGTH = {args.finger_length}")
    if args.max_aperture is not None:
        parts.append(f"MAX_APERTURE = {args.max_aperture}")
    return ", ".join(parts)


def main(argv: list[str] | None = None) -> int:
    """Run the validation; returns the process exit code."""
    args = parse_args(argv)
    known = gripper_setups()
    if args.gripper is not None and args.gripper not in known:
        print(
            f"error: unknown gripper {args.gripper!r}; known grippers: {', '.join(known)}",
            file=sys.stderr,
        )
        return EXIT_USAGE
    if args.samples < 1 or args.seed < 0:
        print("error: --samples must be >= 1 and --seed >= 0", file=sys.stderr)
        return EXIT_USAGE
    if args.objects:
        unknown = [o for o in args.objects if o not in object_types()]
        if unknown:
            print(
                f"error: unknown objects {unknown}; known objects: {', '.join(object_types())}",
                file=sys.stderr,
            )
            return EXIT_USAGE

    names = known if args.all else [args.gripper]
    code = EXIT_PASS
    validated = 0
    for k, name in enumerate(names):
        if k:
            print()
        try:
            report = validate_gripper(
                trial_setup(name, args), samples=args.samples, seed=args.seed, objects=args.objects
            )
        except ValueError as exc:  # e.g. a non-positive --finger-length
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except MenagerieNotFoundError as exc:
            print(f"Gripper {name!r}: model unavailable: {exc}")
            if args.all:
                print(f"RESULT: NOT VALIDATED — the model of {name!r} is not available here")
            else:
                print(f"RESULT: FAIL ✗ — could not load the model of {name!r}")
                code = EXIT_FAIL
            continue
        validated += 1
        if trial_setup(name, args) != get_gripper_setup(name):
            print(f"(trial change: {trial_description(args)})")
        print(report.to_text())
        if not report.passed:
            code = EXIT_FAIL
    if args.all and validated == 0:
        print("error: no gripper model could be loaded", file=sys.stderr)
        code = EXIT_FAIL
    return code


if __name__ == "__main__":
    sys.exit(main())
