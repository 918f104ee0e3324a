#!/usr/bin/env python3
"""Tune the PD gains kp and kd of the 3-(P)RRR under random-matrix uncertainty, in-process.

The objective is J = integral of mean e_x dt + w * integral of std(e_x) dt
over the random-matrix series: a robust tracking cost that rewards gains
that are fast *and* insensitive to the model's uncertainty. SciPy's
Nelder-Mead searches (kp, kd) within bounds; every evaluation is a batch of
one design over the same base study, so all of them run on the same seed
and random streams (common random numbers) and J is a deterministic
function of the gains, which a simplex method needs. An optimiser can learn
the noise of fixed random numbers, so the best design is re-checked on a
fresh seed at the end.

Every design runs the linear-implicit Euler step (`task.integrator`), which
holds the light platform rotation at any gain within the bounds. With the
paper's semi-implicit step the search ends on the kd bound, at the edge of
that step's stability: on a fresh seed a random-matrix sample then diverges,
is lost, and the design the search chose scores J = inf. A design that
loses a sample costs infinity, and the example says which series lost how
many samples from which step, and why (`Evaluation.why_inf`).

No sample count is guessed: each design runs until the mean and the std of
e_x are precise at every step (a confidence-interval half-width of at most
`--relative` of the estimate, with `--floor` m as the floor where e_x is
near 0), from a pilot of `--pilot` samples up to `--max-samples`, and each
stops at its own count. At the end the start and the best design run as one
batch on the fresh seed, and the interval of their difference says whether
the improvement is real (common random numbers make it far narrower than
either objective's). The last line before `--json`'s is that interval.

    pip install ./python scipy
    python examples/optimise_gains.py            # about a minute on two cores
    python examples/optimise_gains.py --toy      # the quick mode: seconds
"""

import argparse
import json
import math

import numpy as np
from scipy.optimize import minimize

import rmuq

BOUNDS = [(1.0, 80.0), (0.5, 5.5)]


def base_study(args, seed):
    return {
        "name": "optimise gains",
        "samples": args.pilot,
        "seed": seed,
        "window_steps": 200,
        "task": {"t_end": args.t_end, "dt": 0.005, "integrator": "linear_implicit_euler"},
        "uncertainty": {
            "model": "random_matrix",
            "random_matrix": {"sigma_m": 0.1, "sigma_c": 0.3, "sigma_e": 0.1},
        },
        "precision": {
            "metric": "e_x",
            "statistic": ["mean", "std"],
            "relative": args.relative,
            "absolute": args.floor,
            "block": args.pilot,
            "max_samples": args.max_samples,
        },
    }


def design(x):
    kp, kd = (float(v) for v in x)
    return {"task.kp": kp, "task.kd": kd}


def objective(study, x, args):
    [evaluation] = rmuq.evaluate(study, [design(x)], threads=args.threads)
    value = evaluation.objective(weight=args.weight)
    if math.isinf(value):
        print(f"  J is inf: {evaluation.why_inf()}")
    return value, samples(evaluation)


def samples(evaluation):
    """The samples the random-matrix series took to reach the target (0 for a failed design)."""
    if evaluation.summary is None:
        return 0
    return next(s["samples"] for s in evaluation.summary["series"] if s["series"] == "random_matrix")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pilot", type=int, default=40, help="samples of each design's pilot")
    p.add_argument("--relative", type=float, default=0.05, help="half-width to reach, relative to the estimate")
    p.add_argument("--floor", type=float, default=2e-4, help="half-width that always suffices, m")
    p.add_argument("--max-samples", type=int, default=2000, help="the budget of each design")
    p.add_argument("--t-end", type=float, default=6.0)
    p.add_argument("--seed", type=int, default=2024)
    p.add_argument("--weight", type=float, default=3.0, help="w in J = int mean e_x + w int std e_x")
    p.add_argument("--kp", type=float, default=5.0, help="starting kp")
    p.add_argument("--kd", type=float, default=2.0, help="starting kd")
    p.add_argument("--evaluations", type=int, default=60, help="most objective evaluations")
    p.add_argument("--threads", type=int, default=None, help="worker threads (default: one per core)")
    p.add_argument("--toy", action="store_true", help="a seconds-long run: 4 samples, 1 s, 20 evaluations")
    p.add_argument("--json", action="store_true", help="print the outcome as one JSON line at the end")
    args = p.parse_args()
    if args.toy:
        args.pilot, args.max_samples, args.t_end, args.evaluations = 8, 64, 1.0, 20

    study = base_study(args, args.seed)
    start = np.array([args.kp, args.kd])
    evaluations = []

    def f(x):
        value, n = objective(study, x, args)
        evaluations.append(value)
        print(f"eval {len(evaluations):3d}  kp={x[0]:8.4f}  kd={x[1]:7.4f}  J={value:.6e}  samples={n}")
        return value

    found = minimize(
        f,
        start,
        method="Nelder-Mead",
        bounds=BOUNDS,
        options={"maxfev": args.evaluations, "xatol": 1e-3, "fatol": 1e-9},
    )
    kp, kd = (float(v) for v in found.x)
    # The same design on a seed the search never saw: the honest estimate.
    fresh = base_study(args, args.seed + 1)
    best, first = rmuq.evaluate(fresh, [design(found.x), design(start)], threads=args.threads)
    recheck, recheck_start = best.objective(weight=args.weight), first.objective(weight=args.weight)
    difference = best.difference(first, weight=args.weight)
    print(f"best       kp={kp:.4f}  kd={kd:.4f}  J={found.fun:.6e} (from {evaluations[0]:.6e})")
    print(f"fresh seed J={recheck:.6e} (the start: {recheck_start:.6e})")
    for which, evaluation in (("best", best), ("start", first)):
        if math.isinf(evaluation.objective(weight=args.weight)):
            print(f"  {which}'s J is inf: {evaluation.why_inf()}")
    if difference is not None:
        print(
            f"best - start on the fresh seed: {difference.estimate:.6e} +- {difference.half_width:.2e} "
            f"({difference.confidence:.0%}, {difference.common_samples} shared samples)"
        )
    else:
        print("best - start on the fresh seed: no interval, since a design lost samples (above)")
    if args.json:
        outcome = {
            "kp": kp,
            "kd": kd,
            "start_kp": args.kp,
            "start_kd": args.kd,
            "start": evaluations[0],
            "best": float(found.fun),
            "recheck": recheck,
            "recheck_start": recheck_start,
            "evaluations": len(evaluations),
            "difference": None if difference is None else [difference.estimate, difference.half_width],
        }
        print(json.dumps(outcome))


if __name__ == "__main__":
    main()
