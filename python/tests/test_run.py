"""In-process runs: numpy results, the same bits as a server and as `rmuq run --local`, errors that name the field."""

import json
import math
import os
import pwd
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import TOKEN_OWNER

import rmuq


def os_user():
    """The name the server gives a caller on its Unix socket."""
    try:
        return pwd.getpwuid(os.geteuid()).pw_name
    except KeyError:
        return f"uid:{os.geteuid()}"

# Every kind of field the study conversion handles, so that a field lost on
# the way changes the numbers.
RICH = {
    "name": "python-rich",
    "samples": 5,
    "seed": 17,
    "window_steps": 7,
    "mechanism": {"kind": "prrr3", "parameters": {"l1": [0.5, 0.51, 0.5], "m_p": 1.6}},
    "task": {
        "z0": [0.3, 0.3, 0.0, 0.05],
        "z_end": [0.35, 0.36, 0.0, 0.05],
        "t_end": 0.25,
        "dt": 0.005,
        "trajectory": "quintic",
        "duration": 0.2,
        "kp": [15, 16, 15, 14],
        "kd": 4,
    },
    "uncertainty": {
        "model": "compare",
        "parametric": {"resample": "once_per_sample", "std": {"m_p": 0.1}},
        "random_matrix": {
            "ensemble": "mean_matched",
            "sigma_m": [[0.0, 0.05], [0.1, 0.2]],
            "sigma_c": 0.3,
            "sigma_e": "calibrated",
        },
        "calibration": {"samples": 5, "sigma_max": 0.8},
    },
}


def same_bits(a, b):
    """Equal arrays, NaN where the other is NaN."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def assert_same_result(a, b):
    assert same_bits(a.step, b.step) and same_bits(a.t, b.t)
    assert a.series.keys() == b.series.keys()
    assert a.metrics == b.metrics and len(a.metrics) > 0
    for name in a.series:
        x, y = a.series[name], b.series[name]
        for field in ("n", "lost", "redraws", "cond_mean", "cond_max"):
            assert same_bits(getattr(x, field), getattr(y, field)), (name, field)
        for metric in a.metrics:
            for stat in rmuq.STATISTICS:
                assert same_bits(x.stats[metric][stat], y.stats[metric][stat]), (name, metric, stat)
    assert (a.schedule is None) == (b.schedule is None)
    if a.schedule is not None:
        for field in ("sigma_m", "sigma_c", "sigma_e", "clamped"):
            assert same_bits(getattr(a.schedule, field), getattr(b.schedule, field)), field
    strip = lambda s: {k: v for k, v in s.items() if k not in ("wall_seconds", "sample_steps_per_second")}
    assert strip(a.summary) == strip(b.summary)


def test_a_result_is_numpy_arrays_over_steps():
    result = rmuq.run(RICH, threads=2)
    steps = 51
    assert isinstance(result.t, np.ndarray) and result.t.shape == (steps,)
    assert list(result.step) == list(range(steps))
    assert result.t[1] == 0.005
    assert set(result.series) == {"nominal", "parametric", "random_matrix"}
    mean = result.series["random_matrix"].stats["e_x"]["mean"]
    assert isinstance(mean, np.ndarray) and mean.dtype == np.float64 and mean.shape == (steps,)
    assert result.series["random_matrix"].n[0] == 5
    assert result.schedule is not None and result.schedule.sigma_m.shape == (steps,)
    assert result.schedule.sigma_c[0] == 0.3
    assert result.summary["steps"] == steps - 1
    assert result.summary["study"]["samples"] == 5
    rm = [s for s in result.summary["series"] if s["series"] == "random_matrix"][0]
    # The summary's integral is the core's; the result's is the same trapezoid.
    assert math.isclose(result.integral("random_matrix"), rm["e_x_mean_integral"], rel_tol=1e-12)


def test_no_running_sample_reads_nan():
    # The slider origin drawn with a 0.5 m STD and no redraws: every one of 40
    # samples fails to close sooner or later (tests/it/engine.rs has the odds).
    study = {
        "samples": 40,
        "seed": 1,
        "task": {"t_end": 0.5},
        "uncertainty": {"model": "parametric", "parametric": {"max_redraws": 0, "std": {"gp": 0.5}}},
    }
    par = rmuq.run(study, threads=2).series["parametric"]
    gone = par.n == 0
    assert gone[-1] and not gone[0], "samples run at first, none is left at the end"
    assert np.isnan(par.stats["e_x"]["mean"][gone]).all()
    assert not np.isnan(par.stats["e_x"]["mean"][~gone]).any()
    assert (par.n + par.lost == 40).all()


def test_the_same_study_gives_the_same_bits_on_any_threads():
    assert_same_result(rmuq.run(RICH, threads=1), rmuq.run(RICH, threads=2))
    assert_same_result(rmuq.run(RICH, threads=1), rmuq.run(RICH, threads=3))


def test_in_process_equals_a_server_run_bit_for_bit(server):
    local = rmuq.run(RICH, threads=2)
    with rmuq.Client(server.address) as client:
        remote = client.run(RICH, timeout=120)
    assert remote.id
    assert_same_result(local, remote)


def test_every_address_form_reaches_the_server(server, monkeypatch):
    tiny = {"samples": 1, "task": {"t_end": 0.01}}
    host_port = server.tcp.removeprefix("http://")
    monkeypatch.delenv("RMUQ_TOKEN", raising=False)
    monkeypatch.delenv("RMUQ_TOKEN_FILE", raising=False)
    for address, token in ((server.address, None), (host_port, server.token), (server.tcp, server.token)):
        with rmuq.Client(address, token=token) as client:
            result = client.run(tiny, timeout=60)
            assert result.summary["steps"] == 2
            assert client.get(result.id).owner == (TOKEN_OWNER if token else os_user())
    # Without a token a TCP listener refuses; $RMUQ_TOKEN is read when token is None.
    with rmuq.Client(server.tcp) as client:
        with pytest.raises(rmuq.StudyError) as refused:
            client.run(tiny, timeout=60)
        assert refused.value.code == "UNAUTHENTICATED", refused.value
    monkeypatch.setenv("RMUQ_TOKEN", server.token)
    with rmuq.Client(server.tcp) as client:
        assert client.get(client.run(tiny, timeout=60).id).owner == TOKEN_OWNER


def test_a_toml_path_is_a_study(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text('samples = 3\nseed = 5\n[task]\nt_end = 0.05\n[uncertainty]\nmodel = "parametric"\n')
    from_file = rmuq.run(path, threads=1)
    from_dict = rmuq.run({"samples": 3, "seed": 5, "task": {"t_end": 0.05}, "uncertainty": {"model": "parametric"}})
    assert_same_result(from_file, from_dict)
    assert_same_result(rmuq.run(str(path)), from_file)


def test_a_bad_dict_names_every_field():
    with pytest.raises(rmuq.InvalidStudy) as e:
        rmuq.run({"samples": "many", "task": {"dtt": 0.1, "kp": [1, "x"]}})
    fields = [f for f, _ in e.value.fields]
    assert fields == ["samples", "task.dtt", "task.kp"], e.value.fields
    assert "unknown field" in e.value.fields[1][1]
    assert isinstance(e.value, ValueError) and isinstance(e.value, rmuq.StudyError)
    assert e.value.code == "INVALID_ARGUMENT"


def test_a_range_is_refused_with_its_field_and_bounds():
    with pytest.raises(rmuq.InvalidStudy) as e:
        rmuq.run({"uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 1.5}}})
    assert e.value.fields[0][0] == "uncertainty.random_matrix.sigma_m"
    assert "0 <= sigma < 1" in e.value.fields[0][1]
    # It reads as the core's error, not as a server's status.
    assert str(e.value) == f"invalid study: uncertainty.random_matrix.sigma_m: {e.value.fields[0][1]}", str(e.value)
    assert "INVALID_ARGUMENT" not in str(e.value)


def test_a_bad_toml_file_names_the_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[task]\ndt = -1\n")
    with pytest.raises(rmuq.InvalidStudy) as e:
        rmuq.run(path)
    assert e.value.fields[0][0] == "task.dt"


def test_the_server_refuses_with_the_same_fields(server):
    bad = {"uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 1.5}}}
    with pytest.raises(rmuq.InvalidStudy) as local:
        rmuq.validate(bad)
    with rmuq.Client(server.address) as client:
        # Refused before anything is sent, by the same rules...
        with pytest.raises(rmuq.InvalidStudy) as before:
            client.run({"task": {"dtt": 1}})
        assert before.value.fields[0][0] == "task.dtt"
        # ...and a range the server checks comes back with its details.
        with pytest.raises(rmuq.InvalidStudy) as remote:
            client.run(bad, timeout=30)
    assert remote.value.fields == local.value.fields


def test_threads_must_be_a_positive_count():
    with pytest.raises(ValueError, match="threads"):
        rmuq.run({"samples": 1}, threads=0)


def test_validate_fills_in_the_defaults():
    text = rmuq.validate({"samples": 2})
    assert "samples = 2" in text and "seed = 0" in text


def test_the_version_is_the_crates():
    import tomllib

    from conftest import REPO

    with open(REPO / "Cargo.toml", "rb") as f:
        assert rmuq.__version__ == tomllib.load(f)["workspace"]["package"]["version"]


def test_to_pandas_has_the_columns_of_stats_csv():
    # pandas is an optional extra: without it the call says how to get it.
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match=r"rmuq\[pandas\]"):
            rmuq.run({"samples": 1, "task": {"t_end": 0.01}}).to_pandas()
        return
    result = rmuq.run({"samples": 2, "task": {"t_end": 0.01}})
    frame = result.to_pandas()
    assert list(frame.columns[:6]) == ["series", "step", "t", "metric", "n", "lost"]
    assert len(frame) == 3 * len(result.metrics)


# The 3-(P)RRR at a step just inside the explicit step's stability limit for
# the nominal robot, with a large constant dispersion of M~: samples drawn
# with a lighter platform go unstable and are lost, the others track.
LOSSY = {
    "samples": 24,
    "seed": 3,
    "window_steps": 20,
    "task": {"t_end": 0.5, "dt": 0.0055},
    "uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 0.7, "sigma_c": 0.1, "sigma_e": 0.05}},
}


def test_a_diverging_study_loses_samples_completes_and_integrates_nothing_over_the_rest():
    result = rmuq.run(LOSSY, threads=2)
    rm = result.series["random_matrix"]
    assert 0 < rm.lost[-1] < 24, "some, not all, samples are lost"
    first = rm.first_lost_step
    assert first is not None and rm.lost[first] > 0 and rm.lost[first - 1] == 0
    assert (rm.n + rm.lost == 24).all()
    assert not np.isnan(rm.mean()).any(), "statistics over the samples still running, never NaN while some run"
    assert np.isfinite(rm.stats["e_x"]["max"]).all(), "a lost sample is never a number in the statistics"
    assert result.integral("random_matrix") is None
    summary = [s for s in result.summary["series"] if s["series"] == "random_matrix"][0]
    assert summary["e_x_mean_integral"] is None and summary["e_x_std_integral"] is None
    assert summary["lost"] == rm.lost[-1] and summary["first_lost_step"] == first
    nominal = result.series["nominal"]
    assert nominal.first_lost_step is None and isinstance(result.integral("nominal"), float)


# A child that runs a small study with the engine's panic injected at step 3
# and says what came of it: a regression hangs the child, not the suite.
PANICKING_RUN = r"""
import json, rmuq
try:
    rmuq.run({"samples": 8, "task": {"t_end": 0.2}, "uncertainty": {"model": "compare"}}, threads=2)
    print(json.dumps({"raised": None}))
except Exception as e:
    print(json.dumps({"raised": type(e).__name__, "message": str(e), "is": [
        isinstance(e, rmuq.EngineError), isinstance(e, rmuq.StudyError), isinstance(e, RuntimeError)]}))
"""


def with_injected_panic(script, timeout=60):
    """Runs ``script`` in a child Python whose engine panics at step 3; returns its
    last line, parsed, and how long it took."""
    env = {**os.environ, "RMUQ_INJECT_PANIC_AT_STEP": "3"}
    started = time.monotonic()
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1]), time.monotonic() - started


def test_an_engine_panic_raises_engine_error_promptly():
    outcome, took = with_injected_panic(PANICKING_RUN)
    assert outcome["raised"] == "EngineError", outcome
    assert outcome["message"].startswith("the engine failed: injected panic at step 3"), outcome
    assert outcome["is"] == [True, True, True]
    assert took < 30, took


def test_a_study_that_fails_in_the_server_s_engine_raises_engine_error(start_server):
    server = start_server(env={"RMUQ_INJECT_PANIC_AT_STEP": "3"})
    with rmuq.Client(server.address) as client:
        started = time.monotonic()
        with pytest.raises(rmuq.EngineError) as e:
            client.run({"samples": 8, "task": {"t_end": 0.2}, "uncertainty": {"model": "compare"}}, timeout=60)
        assert time.monotonic() - started < 30
    assert e.value.code == "INTERNAL"
    assert "the engine failed: injected panic at step 3" in e.value.message


PRECISE = {
    "samples": 30,
    "seed": 23,
    "task": {"t_end": 0.3},
    "uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 0.2, "sigma_c": 0.3, "sigma_e": 0.1}},
    "precision": {"metric": "e_x", "statistic": ["mean", "std"], "absolute": 2e-6, "block": 10, "max_samples": 1000},
}


def test_a_study_run_until_precise_reports_its_samples_and_is_the_fixed_run_of_them(server):
    result = rmuq.run(PRECISE, threads=2)
    found = result.series["random_matrix"].precision
    assert found["reached"] and not found["budget_stopped"], found
    assert 30 < found["samples"] < 1000 and found["half_width"] <= found["target"], found
    fixed = {k: v for k, v in PRECISE.items() if k != "precision"}
    fixed["samples"] = found["samples"]
    alone = rmuq.run(fixed, threads=1)
    for metric in result.metrics:
        for stat in rmuq.STATISTICS:
            a, b = result.series["random_matrix"].stats[metric][stat], alone.series["random_matrix"].stats[metric][stat]
            assert same_bits(a, b), (metric, stat)
    assert same_bits(result.series["random_matrix"].n, alone.series["random_matrix"].n)
    with rmuq.Client(server.address) as client:
        remote = client.run(PRECISE, timeout=120)
    assert_same_result(result, remote)
    assert remote.series["random_matrix"].precision == found


def test_a_printed_result_says_how_each_series_run_until_precise_stopped():
    precise = rmuq.run(PRECISE, threads=2)
    assert "precise at check" in precise.series["random_matrix"].line(), precise.series["random_matrix"].line()
    # A target too small for the budget: the series stops at its budget, and says so.
    short = {**PRECISE, "precision": {**PRECISE["precision"], "absolute": 1e-12, "max_samples": 50}}
    result = rmuq.run(short, threads=2)
    assert result.series["random_matrix"].precision["budget_stopped"]
    printed = str(result)
    assert "random_matrix: 50 samples, 0 lost, stopped at its budget of 50 samples, short of the target" in printed
    assert "stopped at its budget" in repr(result.series["random_matrix"])
