#!/usr/bin/env python3
"""Tune the PD gains kp and kd of the 3-(P)RRR under random-matrix uncertainty.

The objective is J = integral of mean e_x dt + w * integral of std(e_x) dt
over the random-matrix series: a robust tracking cost that rewards gains
that are fast *and* insensitive to the model's uncertainty. Every
evaluation runs with the same seed (common random numbers), so J is a
smooth, deterministic function of the gains and a plain compass search
converges without noise. kd is kept below the limit where the semi-implicit
Euler step of the light platform rotation becomes unstable at dt = 0.005 s;
a trial that loses a sample counts as infinitely bad.

    cargo run --release --bin rmuq-server &        # or any rmuq server
    PYTHONPATH=python python examples/optimise_gains.py   # the local socket; or --server unix:///PATH
"""

import argparse
import json
import math
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "python"))

import rmuq  # noqa: E402

BOUNDS = {"kp": (1.0, 80.0), "kd": (0.5, 5.5)}


def study(kp, kd, args):
    return {
        "name": f"optimise kp={kp:.4g} kd={kd:.4g}",
        "samples": args.samples,
        "seed": args.seed,
        "window_steps": 200,
        "task": {"t_end": args.t_end, "dt": 0.005, "kp": kp, "kd": kd},
        "uncertainty": {
            "model": "random_matrix",
            "random_matrix": {"sigma_m": 0.1, "sigma_c": 0.3, "sigma_e": 0.1},
        },
    }


def objective(client, kp, kd, args):
    result = client.run(study(kp, kd, args), timeout=args.timeout)
    rm = result.series["random_matrix"]
    if rm.lost[-1] > 0:
        return math.inf
    return result.integral("random_matrix", "e_x", "mean") + args.weight * result.integral("random_matrix", "e_x", "std")


def clamp(name, x):
    lo, hi = BOUNDS[name]
    return min(max(x, lo), hi)


def compass_search(f, start, iterations, step=0.5, shrink=0.5, log=print):
    """Minimises f over (kp, kd) by moves of a relative step along each axis,
    halving the step when no move helps. Only improvements are accepted."""
    point = dict(start)
    best = f(**point)
    history = [best]
    log(f"start      kp={point['kp']:8.4f}  kd={point['kd']:7.4f}  J={best:.6e}")
    for it in range(1, iterations + 1):
        moved = False
        for name in ("kp", "kd"):
            for direction in (+1, -1):
                trial = dict(point)
                trial[name] = clamp(name, point[name] * (1 + direction * step))
                if trial[name] == point[name]:
                    continue
                value = f(**trial)
                if value < best:
                    point, best, moved = trial, value, True
                    break
        if not moved:
            step *= shrink
        history.append(best)
        log(f"iter {it:3d}   kp={point['kp']:8.4f}  kd={point['kd']:7.4f}  J={best:.6e}  step={step:.3g}")
    return point, best, history


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default=rmuq.client.DEFAULT_SERVER)
    p.add_argument("--iterations", type=int, default=12)
    p.add_argument("--samples", type=int, default=40)
    p.add_argument("--t-end", type=float, default=6.0)
    p.add_argument("--seed", type=int, default=2024)
    p.add_argument("--weight", type=float, default=3.0, help="w in J = int mean e_x + w int std e_x")
    p.add_argument("--kp", type=float, default=5.0, help="starting kp")
    p.add_argument("--kd", type=float, default=2.0, help="starting kd")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds allowed per study")
    p.add_argument("--json", action="store_true", help="print the outcome as one JSON line at the end")
    args = p.parse_args()

    with rmuq.Client(args.server) as client:
        point, best, history = compass_search(
            lambda kp, kd: objective(client, kp, kd, args),
            {"kp": args.kp, "kd": args.kd},
            args.iterations,
        )
    print(f"best       kp={point['kp']:.4f}  kd={point['kd']:.4f}  J={best:.6e} (from {history[0]:.6e})")
    if args.json:
        print(json.dumps({"kp": point["kp"], "kd": point["kd"], "objective": history}))


if __name__ == "__main__":
    main()
