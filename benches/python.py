#!/usr/bin/env python3
"""Speed of the Python package's in-process calls (BENCHMARKS.md, "Python").

    python benches/python.py overhead      # rmuq.run of a 1-sample, 2-step study: wall and CPU per call
    python benches/python.py batch         # evaluate of 64 designs against 64 rmuq.run calls
    python benches/python.py batch --designs 8 --repeats 1   # smaller
    python benches/python.py server --server unix:///PATH    # Client.evaluate against 64 Client.run calls

Each figure is the median of --repeats runs. The batch's rate is compared
with one large study of the same total work (64 x 100 = 6,400 samples), the
engine's own sample-step rate.
"""

import argparse
import resource
import statistics
import time

import rmuq


def study(samples, t_end):
    return {
        "samples": samples,
        "seed": 3,
        "task": {"t_end": t_end},
        "uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 0.1, "sigma_c": 0.3, "sigma_e": 0.1}},
    }


def timed(f, repeats):
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        f()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def overhead(args):
    tiny = {"samples": 1, "task": {"t_end": 0.005}}
    rmuq.run(tiny, threads=args.threads)
    calls = 200
    per_call = timed(lambda: [rmuq.run(tiny, threads=args.threads) for _ in range(calls)], args.repeats) / calls
    print(f"rmuq.run of a 1-sample, 2-step nominal study: {per_call * 1e3:.3f} ms per call (median of {args.repeats} x {calls})")
    # On a loaded machine the wall time is mostly waiting for a core: the CPU time is the call's own cost.
    before = resource.getrusage(resource.RUSAGE_SELF)
    for _ in range(calls):
        rmuq.run(tiny, threads=args.threads)
    after = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(f"  CPU (user + system) {cpu / calls * 1e3:.3f} ms per call")


STEPS = 1201


def designs_of(args):
    """The base study, its designs, and their work in sample-steps (the
    random-matrix and nominal series of every design)."""
    base = study(args.samples, 6.0)
    designs = [{"task.kp": 10.0 + k * 0.25, "task.kd": 4.0} for k in range(args.designs)]
    return base, designs, args.designs * (args.samples + 1) * STEPS


def one_design(base, design):
    """The study of one design, as a separate call runs it."""
    return {**base, "task": {"t_end": 6.0, "kp": design["task.kp"], "kd": design["task.kd"]}}


def batch(args):
    base, designs, work = designs_of(args)
    rmuq.run(study(1, 0.01), threads=args.threads)
    t_batch = timed(lambda: rmuq.evaluate(base, designs, threads=args.threads), args.repeats)

    def separate():
        for d in designs:
            rmuq.run(one_design(base, d), threads=args.threads)

    t_separate = timed(separate, args.repeats)
    big = study(args.samples * args.designs, 6.0)
    one_work = (args.samples * args.designs + 1) * STEPS
    t_one = timed(lambda: rmuq.run(big, threads=args.threads), args.repeats)
    rate = lambda w, t: w / t / 1e6
    print(f"{args.designs} designs x {args.samples} samples x {STEPS} steps on {args.threads} threads (median of {args.repeats}):")
    print(f"  evaluate (one batch)   {t_batch:8.3f} s  {rate(work, t_batch):6.3f} M sample-steps/s")
    print(f"  {args.designs} x rmuq.run        {t_separate:8.3f} s  {rate(work, t_separate):6.3f} M sample-steps/s")
    print(f"  one study of {args.samples * args.designs} samples {t_one:8.3f} s  {rate(one_work, t_one):6.3f} M sample-steps/s")
    print(f"  batch / one study      {rate(work, t_batch) / rate(one_work, t_one) * 100:6.1f} %")


def server(args):
    base, designs, work = designs_of(args)
    with rmuq.Client(args.server) as client:
        client.run(study(1, 0.01), timeout=60)
        t_batch = timed(lambda: client.evaluate(base, designs, timeout=3600), args.repeats)

        def separate():
            for d in designs:
                client.run(one_design(base, d), timeout=3600)

        t_separate = timed(separate, args.repeats)
    rate = lambda w, t: w / t / 1e6
    print(f"{args.designs} designs x {args.samples} samples x {STEPS} steps on {args.server} (median of {args.repeats}):")
    print(f"  Client.evaluate (one request)  {t_batch:8.3f} s  {rate(work, t_batch):6.3f} M sample-steps/s")
    print(f"  {args.designs} x Client.run             {t_separate:8.3f} s  {rate(work, t_separate):6.3f} M sample-steps/s")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=["overhead", "batch", "server"])
    p.add_argument("--server", default=None, help="for `server`: the server's address (default: the local socket)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--designs", type=int, default=64)
    p.add_argument("--samples", type=int, default=100)
    args = p.parse_args()
    {"overhead": overhead, "batch": batch, "server": server}[args.what](args)


if __name__ == "__main__":
    main()
