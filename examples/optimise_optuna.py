#!/usr/bin/env python3
"""Tune the PD gains kp and kd of the 3-(P)RRR with Optuna, one population per batch on a server.

The objective is the one of optimise_gains.py: J = integral of mean e_x dt +
w * integral of std(e_x) dt over the random-matrix series. Optuna's
ask-and-tell interface proposes a population of designs; the population is
sent as ONE evaluation (rmuq.Client.evaluate: one request, one study per
design, queued and run by the server side by side) and every value is told
back. All designs run on the base study's seed and random streams (common
random numbers), so the comparison between designs carries no Monte Carlo
noise; because a search can learn the noise of fixed random numbers, the
best design is re-checked on a fresh seed at the end, and that re-check is
the last line (before `--json`'s).

Every design runs the linear-implicit Euler step (`task.integrator`), which
holds the light platform rotation at any gain within the bounds: with the
paper's semi-implicit step the best designs sit at the edge of its
stability, and on the fresh seed a random-matrix sample diverges and the
best design scores inf. A design that loses a sample costs infinity (told
to Optuna as a failed trial), and the example says which series lost how
many samples from which step, and why (`Evaluation.why_inf`).

    pip install ./python optuna
    rmuq-server &                                   # the local socket
    python examples/optimise_optuna.py              # or --server unix:///PATH, https://HOST:PORT
    python examples/optimise_optuna.py --toy        # the quick mode: seconds
"""

import argparse
import json
import math

import optuna

import rmuq

KP, KD = (1.0, 80.0), (0.5, 5.5)


def base_study(args, seed):
    return {
        "name": "optimise gains (optuna)",
        "samples": args.samples,
        "seed": seed,
        "window_steps": 200,
        "task": {"t_end": args.t_end, "dt": 0.005, "integrator": "linear_implicit_euler"},
        "uncertainty": {
            "model": "random_matrix",
            "random_matrix": {"sigma_m": 0.1, "sigma_c": 0.3, "sigma_e": 0.1},
        },
    }


def design(kp, kd):
    return {"task.kp": kp, "task.kd": kd}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default=None, help="server address (default: the local socket)")
    p.add_argument("--samples", type=int, default=40)
    p.add_argument("--t-end", type=float, default=6.0)
    p.add_argument("--seed", type=int, default=2024, help="the study's seed (common random numbers)")
    p.add_argument("--weight", type=float, default=3.0, help="w in J = int mean e_x + w int std e_x")
    p.add_argument("--population", type=int, default=16, help="designs per batch")
    p.add_argument("--generations", type=int, default=6, help="batches")
    p.add_argument("--toy", action="store_true", help="a seconds-long run: 4 samples, 1 s, 3 batches of 6")
    p.add_argument("--json", action="store_true", help="print the outcome as one JSON line at the end")
    args = p.parse_args()
    if args.toy:
        args.samples, args.t_end, args.population, args.generations = 4, 1.0, 6, 3

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    search = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=args.seed))
    study = base_study(args, args.seed)
    history = []
    with rmuq.Client(args.server) as client:
        for generation in range(args.generations):
            trials = [search.ask() for _ in range(args.population)]
            designs = [design(t.suggest_float("kp", *KP), t.suggest_float("kd", *KD)) for t in trials]
            batch = client.evaluate(study, designs, timeout=600)
            for trial, evaluation in zip(trials, batch):
                value = evaluation.objective(weight=args.weight)
                if math.isinf(value):
                    print(f"  J is inf at {trial.params}: {evaluation.why_inf()}")
                    search.tell(trial, state=optuna.trial.TrialState.FAIL)
                else:
                    search.tell(trial, value)
            best = search.best_trial
            history.append(best.value)
            print(f"batch {generation + 1}: {len(designs)} designs, best J={best.value:.6e} at {best.params}")
        kp, kd = search.best_params["kp"], search.best_params["kd"]
        # The same design on a seed the search never saw: the honest estimate.
        [fresh] = client.evaluate(base_study(args, args.seed + 1), [design(kp, kd)], timeout=600)
    recheck = fresh.objective(weight=args.weight)
    print(f"best       kp={kp:.4f}  kd={kd:.4f}  J={search.best_value:.6e}")
    if math.isinf(recheck):
        print(f"  J is inf on the fresh seed: {fresh.why_inf()}")
    print(f"fresh seed J={recheck:.6e}")
    if args.json:
        outcome = {
            "kp": kp,
            "kd": kd,
            "best": search.best_value,
            "history": history,
            "recheck": recheck,
            "trials": len(search.trials),
        }
        print(json.dumps(outcome))


if __name__ == "__main__":
    main()
