"""rmuq.Client.run() and rmuq.run() checked against `rmuq run --local`.

usage: run_study.py SERVER STUDY.toml STATS.csv

The study file is run on the server through the Python client and in this
process, and every per-step statistic of both must equal the local run's
stats.csv exactly (float() of Rust's shortest round-trip digits is the same
double; an empty field is NaN).
"""

import math
import sys

import rmuq

server, study_path, stats_path = sys.argv[1:4]
with rmuq.Client(server) as client:
    remote = client.run(study_path, timeout=120)
    # The caller is who the socket says it is; a listing of another owner's studies is empty.
    record = client.get(remote.id)
    assert record.owner, record
    assert len(client.list(owner="python-test")) == 0
local = rmuq.run(study_path, threads=2)

expected = {}
with open(stats_path) as f:
    header = next(f).strip().split(",")
    for line in f:
        row = dict(zip(header, line.rstrip("\n").split(",")))
        expected[(row["series"], int(row["step"]), row["metric"])] = row

checked = 0
for result in (remote, local):
    assert list(result.step) == list(range(len(result.t))), "every step once, in order"
    # The metric names come from the mechanism (the server's study record, or
    # the plan in process), in stats.csv's order.
    assert list(result.metrics) == list(dict.fromkeys(k[2] for k in expected)), result.metrics
    rows = dict(expected)
    for name, series in result.series.items():
        for k, step in enumerate(result.step):
            for metric in result.metrics:
                row = rows.pop((name, int(step), metric))
                assert float(row["t"]) == result.t[k]
                assert int(row["n"]) == series.n[k], (name, step, metric)
                for stat in rmuq.STATISTICS:
                    got = series.stats[metric][stat][k]
                    if row[stat]:
                        assert got == float(row[stat]), (name, step, metric, stat, got, row[stat])
                    else:
                        assert math.isnan(got), (name, step, metric, stat, got)
                    checked += 1
    assert not rows, f"rows the Python result lacks: {sorted(rows)[:3]}"
    assert result.schedule is not None and len(result.schedule.sigma_m) == len(result.t)

# Refusals: an unknown key and a range, both naming the field, before anything is queued.
with rmuq.Client(server) as client:
    before = len(client.list())
    for bad, field, words in [
        ({"samples": 3, "task": {"dtt": 0.1}}, "task.dtt", "unknown field"),
        (
            {"uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 1.5}}},
            "uncertainty.random_matrix.sigma_m",
            "0 <= sigma < 1",
        ),
    ]:
        try:
            client.run(bad, timeout=30)
            raise AssertionError(f"{field} is refused")
        except rmuq.InvalidStudy as e:
            assert [f for f, _ in e.fields] == [field], e.fields
            assert words in e.fields[0][1], e.fields
    assert len(client.list()) == before, "a refused study is never queued"

print(f"checked {checked // 2} statistics")
