"""The examples at toy size: SciPy on in-process batches (no server), Optuna on batches on a server."""

import json
import math
import subprocess
import sys

from conftest import REPO


def test_the_gain_example_improves_its_objective():
    script = REPO / "examples" / "optimise_gains.py"
    out = subprocess.run([sys.executable, str(script), "--toy", "--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    outcome = json.loads(lines[-1])
    assert outcome["evaluations"] > 3
    assert outcome["best"] < outcome["start"], outcome
    assert (outcome["kp"], outcome["kd"]) != (outcome["start_kp"], outcome["start_kd"])
    # The re-check with a fresh seed is a real second estimate of the same
    # design, and the design holds there: no sample lost, a finite J.
    assert outcome["recheck"] != outcome["best"] and math.isfinite(outcome["recheck"]), outcome
    assert "J is inf" not in out.stdout, out.stdout
    # It ends with what its docstring promises: the interval of best - start on the fresh seed.
    fresh, interval = lines[-3], lines[-2]
    assert fresh.startswith("fresh seed J=") and "inf" not in fresh, lines[-4:]
    assert interval.startswith("best - start on the fresh seed: ") and " +- " in interval, lines[-4:]
    estimate, half_width = outcome["difference"]
    assert math.isfinite(estimate) and half_width > 0, outcome


def test_the_optuna_example_runs_each_population_as_one_batch_on_a_server(server):
    script = REPO / "examples" / "optimise_optuna.py"
    args = [sys.executable, str(script), "--toy", "--json", "--server", server.address]
    out = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    outcome = json.loads(lines[-1])
    assert outcome["trials"] == 3 * 6, outcome
    history = outcome["history"]
    assert len(history) == 3 and all(b <= a for a, b in zip(history, history[1:])), history
    assert 1.0 <= outcome["kp"] <= 80.0 and 0.5 <= outcome["kd"] <= 5.5
    assert outcome["recheck"] != outcome["best"] and math.isfinite(outcome["recheck"]), outcome
    assert lines[-2].startswith("fresh seed J=") and "inf" not in lines[-2], lines[-3:]
