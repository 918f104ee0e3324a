"""Results that read well: short prints, the mechanism's own figures, the gravity dispersion, state names, the work of a study."""

import logging
import math

import numpy as np
import pytest
from conftest import REPO

import rmuq
from rmuq.result import integral

PLANAR2R = (REPO / "examples/robots/planar2r.urdf").read_text()

# The URDF form of the two-link arm, under both models with every
# dispersion calibrated (gravity's too).
URDF = {
    "name": "python-urdf",
    "samples": 4,
    "seed": 11,
    "mechanism": {"kind": "urdf", "urdf_text": PLANAR2R},
    "task": {"q0": [0.0, 1.2], "q_end": [0.6, 0.8], "t_end": 0.15},
    "uncertainty": {"model": "compare", "calibration": {"samples": 6}},
}

# The paper's robot over its whole task: 1,201 steps of three series.
PAPER = {"name": "python-paper", "samples": 3, "seed": 2, "uncertainty": {"model": "compare"}}


def test_a_result_prints_a_few_lines_not_its_arrays():
    result = rmuq.run(PAPER, threads=2)
    text = str(result)
    assert text == repr(result)
    lines = text.splitlines()
    assert len(lines) == 1 + 3, text
    assert len(text) < 600, f"{len(text)} characters: {text}"
    assert "'python-paper'" in lines[0] and "1201 steps" in lines[0] and "prrr3" in lines[0], lines[0]
    for line, name in zip(lines[1:], ("nominal", "parametric", "random_matrix")):
        assert line.strip().startswith(f"{name}: "), line
        assert "0 lost" in line and "final e_x " in line and "e_phi " in line, line
    assert "1 sample," in lines[1] and "3 samples," in lines[2]
    for part in (result.series["random_matrix"], result.schedule, result.series["nominal"].figures):
        assert len(repr(part)) < 300 and "\n" not in repr(part), repr(part)


def test_an_evaluation_prints_its_design_and_its_series_in_a_few_lines():
    base = {**URDF, "task": {**URDF["task"], "t_end": 0.05}}
    batch = rmuq.evaluate(base, [{"task.kp": [20, 20]}], threads=2)
    text = str(batch[0])
    assert len(text.splitlines()) == 1 + 3 and len(text) < 600, text
    assert "'task.kp': [20, 20]" in text and "final e_x " in text and "e_q " in text and "e_phi" not in text, text


def test_a_urdf_robot_s_figures_are_its_own_metrics():
    result = rmuq.run(URDF, threads=2)
    assert result.metrics[:4] == ("e_q", "e_x", "q_1", "q_2") and "e_phi" not in result.metrics
    for name, series in result.series.items():
        figures = series.figures
        assert set(figures.metrics) == set(result.metrics), name
        assert isinstance(figures.final_e_q_mean, float) and isinstance(figures.final_e_q_std, float)
        assert figures.final_e_q_mean == series.stats["e_q"]["mean"][-1]
        with pytest.raises(AttributeError, match="e_phi.*one of: e_q, e_x, q_1, q_2"):
            figures.final_e_phi_mean
        # Any metric and statistic, integrated as the core integrates.
        for metric in result.metrics:
            for statistic in rmuq.STATISTICS:
                assert figures.integral(metric, statistic) == integral(result.t, series.stats[metric][statistic])
                assert figures.final(metric, statistic) == series.stats[metric][statistic][-1]
        assert figures.q_2_p95_integral == figures.integral("q_2", "p95")
        assert figures.e_x_mean_integral == figures.integral("e_x", "mean") == result.integral(name)
    # summary.json carries no empty e_phi fields for a serial robot.
    for s in result.summary["series"]:
        assert "final_e_phi_mean" not in s and "final_e_phi_std" not in s
        assert set(s["metrics"]) == set(result.metrics)
        assert set(s["metrics"]["q_1"]) == {f"final_{x}" for x in rmuq.STATISTICS} | {
            f"{x}_integral" for x in rmuq.STATISTICS
        }


def test_the_built_ins_figures_keep_e_phi_and_have_no_e_q():
    figures = rmuq.run({"samples": 2, "task": {"t_end": 0.05}}, threads=1).series["nominal"].figures
    assert isinstance(figures.final_e_phi_mean, float)
    with pytest.raises(AttributeError, match="e_q"):
        figures.final_e_q_mean


def test_the_schedule_has_sigma_g_where_the_study_calibrated_gravity_s_dispersion():
    result = rmuq.run(URDF, threads=2)
    sigma_g = result.schedule.sigma_g
    assert isinstance(sigma_g, np.ndarray) and sigma_g.dtype == np.float64 and sigma_g.shape == result.t.shape
    assert np.isfinite(sigma_g).all() and (sigma_g >= 0).all()
    assert "sigma_g" in repr(result.schedule)
    builtin = rmuq.run({"samples": 2, "task": {"t_end": 0.05}, "uncertainty": {"model": "random_matrix"}})
    assert builtin.schedule.sigma_g is None, "the built-ins have no gravity"


def test_a_server_run_has_the_same_sigma_g_and_figures(server):
    local = rmuq.run(URDF, threads=2)
    with rmuq.Client(server.address) as client:
        remote = client.run(URDF, timeout=120)
    assert remote.schedule.sigma_g.tobytes() == local.schedule.sigma_g.tobytes()
    for name in local.series:
        assert remote.series[name].figures.metrics == local.series[name].figures.metrics
    assert f"server study {remote.id}" in str(remote)


def test_an_objective_may_name_any_metric_and_statistic_and_refuses_what_the_study_lacks():
    evaluation = rmuq.evaluate(URDF, [{}], threads=2)[0]
    rm = evaluation.series["random_matrix"]
    assert evaluation.objective() == rm.e_x_mean_integral
    assert evaluation.objective(2.0, metric="e_q", statistic="p95") == rm.integral("e_q", "p95") + 2.0 * rm.integral(
        "e_q", "std"
    )
    assert evaluation.objective(metric="q_1", statistic="max", over="final") == rm.final("q_1", "max")
    with pytest.raises(ValueError, match=r"metric: 'e_phi' is not a metric this study reports; one of: e_q, e_x"):
        evaluation.objective(metric="e_phi")
    with pytest.raises(ValueError, match=r"statistic: 'p99'.*mean, std, min, max, p05, p50, p95"):
        evaluation.objective(statistic="p99")
    with pytest.raises(ValueError, match=r"over: 'sum'.*integral, final"):
        evaluation.objective(over="sum")


def test_list_gives_state_names_and_filters_by_them(server):
    with rmuq.Client(server.address) as client:
        done = client.run({"name": "listed", "samples": 1, "task": {"t_end": 0.01}}, timeout=60)
        listed = client.list()
        assert listed and all(s.state in rmuq.STATES for s in listed), [s.state for s in listed]
        mine = next(s for s in listed if s.id == done.id)
        assert (mine.state, mine.name, mine.study_name) == ("succeeded", f"studies/{done.id}", "listed")
        assert mine.steps_done == mine.total_steps == 3 and mine.create_time.tzinfo is not None
        assert mine.summary["steps"] == 2, "a succeeded study's summary as summary.json holds it"
        assert "succeeded" in repr(mine) and len(repr(mine)) < 200
        for state in ("succeeded", "SUCCEEDED"):
            assert done.id in {s.id for s in client.list(state=state)}
        assert done.id not in {s.id for s in client.list(state="failed")}
        with pytest.raises(ValueError, match=r"state: 'done' is not a state; one of: queued, running, succeeded"):
            client.list(state="done")
        assert client.get(done.id).state == "succeeded"


def test_a_submission_tells_its_work_and_after_a_run_its_expected_time(start_server, caplog):
    server = start_server()
    tiny = {"samples": 5, "task": {"t_end": 0.1}}
    with rmuq.Client(server.address) as client, caplog.at_level(logging.INFO, logger="rmuq"):
        first = client.create(tiny)
        assert isinstance(first, rmuq.StudyInfo) and first.state == "queued"
        assert first.sample_steps == 5 * 21 and first.estimated_seconds is None, first
        assert f"queued {first.name}: 105 sample-steps, no run time estimate yet" in caplog.text, caplog.text
        wall = client.result(first.id, timeout=60).summary["wall_seconds"]
        second = client.create(tiny)
        assert second.estimated_seconds is not None and math.isclose(second.estimated_seconds, wall, rel_tol=1e-12)
        assert f"queued {second.name}: 105 sample-steps, about " in caplog.text, caplog.text
        client.result(second.id, timeout=60)
