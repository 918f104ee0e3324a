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
fresh seed at the end. kd is kept below the limit where the semi-implicit
Euler step of the light platform rotation becomes unstable at dt = 0.005 s;
a design that loses a sample costs infinity.

    pip install ./python scipy
    python examples/optimise_gains.py            # about a minute on two cores
    python examples/optimise_gains.py --toy      # seconds
"""

import argparse
import json

import numpy as np
from scipy.optimize import minimize

import rmuq

BOUNDS = [(1.0, 80.0), (0.5, 5.5)]


def base_study(args, seed):
    return {
        "name": "optimise gains",
        "samples": args.samples,
        "seed": seed,
        "window_steps": 200,
        "task": {"t_end": args.t_end, "dt": 0.005},
        "uncertainty": {
            "model": "random_matrix",
            "random_matrix": {"sigma_m": 0.1, "sigma_c": 0.3, "sigma_e": 0.1},
        },
    }


def objective(study, x, args):
    kp, kd = (float(v) for v in x)
    [evaluation] = rmuq.evaluate(study, [{"task.kp": kp, "task.kd": kd}], threads=args.threads)
    return evaluation.objective(weight=args.weight)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=40)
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
        args.samples, args.t_end, args.evaluations = 4, 1.0, 20

    study = base_study(args, args.seed)
    start = np.array([args.kp, args.kd])
    evaluations = []

    def f(x):
        value = objective(study, x, args)
        evaluations.append(value)
        print(f"eval {len(evaluations):3d}  kp={x[0]:8.4f}  kd={x[1]:7.4f}  J={value:.6e}")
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
    recheck = objective(fresh, found.x, args)
    recheck_start = objective(fresh, start, args)
    print(f"best       kp={kp:.4f}  kd={kd:.4f}  J={found.fun:.6e} (from {evaluations[0]:.6e})")
    print(f"fresh seed J={recheck:.6e} (the start: {recheck_start:.6e})")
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
        }
        print(json.dumps(outcome))


if __name__ == "__main__":
    main()
