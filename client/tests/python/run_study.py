"""rmuq.run() against a test server, checked against `rmuq run --local`.

usage: run_study.py SERVER STUDY.toml STATS.csv

The study is read into a dict with rmuq.load, run through the Python
package, and every per-step statistic must equal the local run's stats.csv
exactly (float() of Rust's shortest round-trip digits is the same double).
"""

import sys

import rmuq

server, study_path, stats_path = sys.argv[1:4]
study = rmuq.load(study_path)
result = rmuq.run(study, server=server, timeout=120)

expected = {}
with open(stats_path) as f:
    header = next(f).strip().split(",")
    for line in f:
        row = dict(zip(header, line.rstrip("\n").split(",")))
        expected[(row["series"], int(row["step"]), row["metric"])] = row

assert result.steps == list(range(len(result.t))), "every step once, in order"
# The metric names come from the server's study record, in stats.csv's order.
assert list(result.metrics) == list(dict.fromkeys(k[2] for k in expected)), result.metrics
checked = 0
for name, series in result.series.items():
    for k, step in enumerate(result.steps):
        for metric in result.metrics:
            row = expected.pop((name, step, metric))
            assert float(row["t"]) == result.t[k]
            assert int(row["n"]) == series.n[k], (name, step, metric)
            for stat in rmuq.STATISTICS:
                got = series.stats[metric][stat][k]
                want = float(row[stat]) if row[stat] else None
                assert got == want, (name, step, metric, stat, got, want)
                checked += 1
assert not expected, f"rows the Python result lacks: {sorted(expected)[:3]}"
assert result.sigma is not None and len(result.sigma["sigma_m"]) == len(result.t)
assert result.summary["steps"] == len(result.t) - 1
integral = result.integral("random_matrix")
summary_integral = [s for s in result.summary["series"] if s["series"] == "random_matrix"][0]["e_x_mean_integral"]
assert abs(integral - summary_integral) <= 1e-12 * abs(summary_integral), (integral, summary_integral)

# Refusals: an unknown key here, a range on the server, both naming the field.
try:
    rmuq.run({"samples": 3, "task": {"dtt": 0.1}}, server=server, timeout=30)
    raise AssertionError("an unknown key is refused")
except ValueError as e:
    assert str(e).startswith("task.dtt: unknown field"), e
try:
    bad = {"uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 1.5}}}
    rmuq.run(bad, server=server, timeout=30)
    raise AssertionError("sigma_m = 1.5 is refused")
except rmuq.StudyError as e:
    assert e.code == "INVALID_ARGUMENT", e
    assert "uncertainty.random_matrix.sigma_m: must satisfy 0 <= sigma < 1" in e.message, e

# The caller is who the socket says it is; a listing of another owner's studies is empty.
with rmuq.Client(server) as client:
    theirs = client.list(owner="python-test")
    assert len(theirs) == 0, theirs
    record = client.get(result.id)
    assert record.state == rmuq.client.studies_pb2.SUCCEEDED

print(f"checked {checked} statistics")
