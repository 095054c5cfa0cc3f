"""Narrow-passage benchmark: shelves, under-table clutter and bookcases, ours vs OMPL RRT-Connect.

Problems come from ``scripts/narrow_scenes.py`` (seeded; see its docstring). A drawn
problem counts as valid when its start and goal are collision-free and some planner
reaches the goal within ``--verify-timeout`` (ours first, then OMPL RRT-Connect); the
valid set is kept in a JSON file (``--problems-file``) so later runs plan the same
problems. Then every valid problem is planned by ``Arm.plan_to_configuration`` (timeout
``--timeout``, certified paths) and by OMPL's RRT-Connect (``uv pip install ompl``) on the
same checker with the same 5 mm edge resolution (``bench_planning.ompl_rrt_connect``;
timeout ``--ompl-timeout``, its failures count at that time), one after the other on each
problem, the order alternating from problem to problem.

    uv run python scripts/bench_narrow.py --problems 70            # 210 problems
    uv run python scripts/bench_narrow.py --families shelf --problems 10 --no-ompl
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))

import narrow_scenes as ns
from bench_planning import PROGRESS, ompl_available, ompl_rrt_connect

from mj_manipulator.planning.arm_planner import planning_context

#: First seed of each family (seeds of different families never overlap).
SEED_BASE = {"shelf": 100_000, "under_table": 200_000, "bookcase": 300_000}


def _ours(problem: ns.NarrowProblem, timeout: float, seed: int):
    _, arm = ns.problem_arm(problem)
    # the scene's one-time set-up (lever arms, certified pairs) stays outside the timing,
    # as OMPL's does (``_ompl`` syncs the context before its clock starts)
    planning_context(arm).sync()
    return arm.plan_to_configuration(problem.goal, timeout=timeout, seed=seed)


def _ompl(problem: ns.NarrowProblem, timeout: float):
    _, arm = ns.problem_arm(problem)
    ctx = planning_context(arm)
    ctx.sync()
    return ompl_rrt_connect(
        ctx.space, ctx.checker.is_valid, ctx.lever_arms, problem.start, problem.goal, timeout
    )


def collect(args) -> dict[str, list[ns.NarrowProblem]]:
    """Valid problems per family, from the problems file and new draws as needed."""
    path = Path(args.problems_file)
    stored = json.loads(path.read_text()) if path.exists() else {}
    out: dict[str, list[ns.NarrowProblem]] = {}
    use_ompl = ompl_available()
    for family in args.families:
        entry = stored.setdefault(family, {"next_seed": SEED_BASE[family], "valid": [], "drawn": 0})
        entry.setdefault("unreachable", 0)
        entry.setdefault("no_pair", 0)
        bar = tqdm(total=args.problems, desc=f"drawing {family}", **PROGRESS)
        bar.update(min(len(entry["valid"]), args.problems))
        while len(entry["valid"]) < args.problems:
            seed = entry["next_seed"]
            entry["next_seed"] += 1
            entry["drawn"] += 1
            problem = ns.generate(family, seed)
            if problem is None:
                entry["no_pair"] += 1
                continue
            r = _ours(problem, args.verify_timeout, 12345)
            reached = bool(r.success)
            if not reached and use_ompl:
                reached = bool(_ompl(problem, args.verify_timeout)[0])
            if not reached:
                entry["unreachable"] += 1
                continue
            entry["valid"].append(problem.to_dict())
            bar.update()
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(stored))
        bar.close()
        out[family] = [ns.NarrowProblem.from_dict(d) for d in entry["valid"][: args.problems]]
        print(
            f"{family}: {len(out[family])} valid problems; of {entry['drawn']} draws, "
            f"{entry['no_pair']} had no collision-free start/goal pair and "
            f"{entry['unreachable']} no path within {args.verify_timeout:g} s (any planner)"
        )
    return out


def run(args, problems: dict[str, list[ns.NarrowProblem]]) -> None:
    """Plan every problem with both planners; print per-family and overall summaries."""
    use_ompl = ompl_available() and not args.no_ompl
    rows = []
    for family, items in problems.items():
        for k, problem in enumerate(tqdm(items, desc=family, **PROGRESS)):
            ompl = (False, float("nan"), 0.0, 0)
            if use_ompl and k % 2 == 1:
                ompl = _ompl(problem, args.ompl_timeout)
            r = _ours(problem, args.timeout, k)
            if use_ompl and k % 2 == 0:
                ompl = _ompl(problem, args.ompl_timeout)
            st = r.stats
            rows.append({
                "family": family, "seed": problem.seed, "ok": bool(r.success),
                "time": r.planning_time, "length": r.path_length if r.success else np.nan,
                "search": st.get("search_time", np.nan), "smooth": st.get("smoothing_time", np.nan),
                "certify": st.get("validation_time", np.nan), "status": r.status.name,
                "ompl_ok": bool(ompl[0]), "ompl_time": float(ompl[1]), "ompl_length": ompl[2],
            })  # fmt: skip
            if args.verbose:
                ours_ms = r.planning_time * 1e3
                tqdm.write(
                    f"  {family} {problem.seed}: ours {r.status.name} {ours_ms:.0f} ms"
                    f" | OMPL {ompl[0]} {ompl[1] * 1e3:.0f} ms"
                )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    _report(rows, use_ompl, args)


def _report(rows: list[dict], use_ompl: bool, args) -> None:
    def line(name: str, sel: list[dict]) -> None:
        t = np.array([r["time"] for r in sel]) * 1e3
        ok = sum(r["ok"] for r in sel)
        within = sum(r["ok"] and r["time"] <= args.timeout for r in sel)
        solved = [r for r in sel if r["ok"]]
        phases = np.array([[r["search"], r["smooth"], r["certify"]] for r in solved]) * 1e3
        ph = np.median(phases, axis=0) if len(solved) else [np.nan] * 3
        text = (
            f"{name:<12} {len(sel):>4} problems: ours solved {ok} ({100 * within / len(sel):.1f} % "
            f"within {args.timeout:g} s), median {np.median(t):.0f} / p95 "
            f"{np.percentile(t, 95):.0f} / max {t.max():.0f} ms (search {ph[0]:.0f}, smoothing "
            f"{ph[1]:.0f}, certifying {ph[2]:.0f} ms)"
        )
        if use_ompl:
            o = np.array([r["ompl_time"] for r in sel]) * 1e3
            o_ok = sum(r["ompl_ok"] for r in sel)
            o_1s = sum(r["ompl_ok"] and r["ompl_time"] <= args.timeout for r in sel)
            ours_len = np.nanmedian([r["length"] for r in sel])
            ompl_len = np.median([r["ompl_length"] for r in sel if r["ompl_ok"]] or [np.nan])
            text += (
                f"\n{'':<12} OMPL RRT-Connect solved {o_ok} ({100 * o_ok / len(sel):.1f} %; "
                f"{o_1s} within {args.timeout:g} s), median {np.median(o):.0f} ms; OMPL / ours "
                f"median time {np.median(o) / np.median(t):.1f}x, per-problem median "
                f"{np.median(o / t):.1f}x; path length ours {ours_len:.2f} vs OMPL "
                f"{ompl_len:.2f} rad"
            )
        print(text)

    print(f"== narrow passages: timeout {args.timeout:g} s, OMPL timeout {args.ompl_timeout:g} s")
    for family in dict.fromkeys(r["family"] for r in rows):
        line(family, [r for r in rows if r["family"] == family])
    line("all", rows)
    fails = [r for r in rows if not (r["ok"] and r["time"] <= args.timeout)]
    for r in fails:
        print(f"   not solved within {args.timeout:g} s: {r['family']} {r['seed']} {r['status']}")


def main(argv: list[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", default=list(ns.FAMILIES), choices=ns.FAMILIES)
    parser.add_argument("--problems", type=int, default=70, help="valid problems per family")
    parser.add_argument("--timeout", type=float, default=1.0)
    parser.add_argument("--ompl-timeout", type=float, default=10.0)
    parser.add_argument("--verify-timeout", type=float, default=20.0)
    parser.add_argument("--problems-file", default="out/narrow_problems.json")
    parser.add_argument("--json", help="write per-problem rows here")
    parser.add_argument("--no-ompl", action="store_true")
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args(argv)
    run(args, collect(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
