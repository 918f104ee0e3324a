"""Batches of designs, in-process and on a server: each design is its own single run bit for bit; refusals name the design."""

import json
import math
import time

import numpy as np
import pytest

import rmuq
from test_run import assert_same_result, with_injected_panic

BASE = {
    "samples": 4,
    "seed": 23,
    "task": {"t_end": 0.2},
    "uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 0.2, "sigma_c": 0.3, "sigma_e": 0.1}},
}

DESIGNS = [
    {"task.kp": [20, 20, 20, 20], "task.kd": [4, 4, 4, 4]},
    {},
    {"task.kp": np.float64(9.5), "mechanism.parameters.l1": 0.52},
    {"uncertainty.random_matrix.sigma_c": 0.1, "samples": 3},
    {"task.kd": np.array([3.0, 3.0, 3.0, 3.0])},
]


def overridden(design):
    study = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for path, value in design.items():
        node = study
        *parents, leaf = path.split(".")
        for key in parents:
            node[key] = dict(node.get(key, {}))
            node = node[key]
        node[leaf] = value.tolist() if hasattr(value, "tolist") else value
    return study


def test_each_design_equals_its_own_run_bit_for_bit():
    batch = rmuq.evaluate(BASE, DESIGNS, threads=2, full=True)
    assert len(batch) == len(DESIGNS)
    for design, evaluation in zip(DESIGNS, batch):
        assert evaluation.design == design
        alone = rmuq.run(overridden(design), threads=1)
        assert_same_result(evaluation.result, alone)
        figures = evaluation.series["random_matrix"]
        assert figures.e_x_mean_integral == alone.integral("random_matrix", "e_x", "mean")
        assert figures.e_x_std_integral == alone.integral("random_matrix", "e_x", "std")
        assert figures.final_e_x_mean == alone.series["random_matrix"].mean()[-1]
        assert figures.lost == 0


def test_the_figures_come_without_the_statistics_unless_asked_for():
    batch = rmuq.evaluate(BASE, DESIGNS[:2], threads=2)
    assert all(e.result is None for e in batch)
    full = rmuq.evaluate(BASE, DESIGNS[:2], threads=1, full=True)
    assert [e.series for e in batch] == [e.series for e in full]
    assert batch[0].objective(weight=2.0) == (
        batch[0].series["random_matrix"].e_x_mean_integral + 2.0 * batch[0].series["random_matrix"].e_x_std_integral
    )


def test_a_bad_override_names_the_design_and_the_field():
    designs = [{"task.kp": 20}, {}, {"task.kpp": 1}, {"task.kp": "fast"}, {"task.dt": -1.0}, {"seed": 3}]
    with pytest.raises(rmuq.InvalidStudy) as e:
        rmuq.evaluate(BASE, designs)
    fields = [f for f, _ in e.value.fields]
    assert fields == ["designs[2].task.kpp", "designs[3].task.kp", "designs[4].task.dt", "designs[5].seed"]
    assert "common random numbers" in e.value.fields[3][1]


def test_a_bad_base_is_named_as_in_the_study_file(tmp_path):
    path = tmp_path / "base.toml"
    path.write_text("samples = 0\n")
    with pytest.raises(rmuq.InvalidStudy) as e:
        rmuq.evaluate(path, [{"task.kp": 20}])
    assert e.value.fields[0][0] == "samples"


def test_field_names_are_strings():
    with pytest.raises(TypeError, match=r"designs\[0\]"):
        rmuq.evaluate(BASE, [{1: 2}])


def numbers(summary):
    """A summary without its wall-clock figures, which no two runs share."""
    return {k: v for k, v in summary.items() if k not in ("wall_seconds", "sample_steps_per_second")}


def test_a_server_evaluation_equals_the_in_process_batch_bit_for_bit(server):
    local = rmuq.evaluate(BASE, DESIGNS, threads=2, full=True)
    with rmuq.Client(server.address) as client:
        remote = client.evaluate(BASE, DESIGNS, full=True, timeout=120)
        quick = client.evaluate(BASE, DESIGNS, timeout=120)
    assert len(remote) == len(quick) == len(DESIGNS)
    ids = set()
    for mine, theirs, summary_only, design in zip(local, remote, quick, DESIGNS):
        assert theirs.design == design and summary_only.result is None
        assert_same_result(mine.result, theirs.result)
        assert numbers(theirs.summary) == numbers(mine.summary)
        assert theirs.series == mine.series == summary_only.series
        ids.add(theirs.result.id)
    assert len(ids) == len(DESIGNS), "one study per design"


def test_the_server_refuses_a_bad_design_by_index_and_field_before_queueing(server):
    designs = [{"task.kp": 20}, {"task.kpp": 1}, {"task.dt": -1.0}, {"seed": 3}]
    with pytest.raises(rmuq.InvalidStudy) as local:
        rmuq.evaluate(BASE, designs)
    with rmuq.Client(server.address) as client:
        before = len(client.list())
        with pytest.raises(rmuq.InvalidStudy) as remote:
            client.evaluate(BASE, designs, timeout=60)
        assert len(client.list()) == before, "nothing of a refused batch is queued"
    assert remote.value.fields == local.value.fields
    assert [f for f, _ in remote.value.fields] == ["designs[1].task.kpp", "designs[2].task.dt", "designs[3].seed"]


def test_a_repeated_evaluation_request_returns_the_same_studies(server):
    with rmuq.Client(server.address) as client:
        first = client.evaluate(BASE, DESIGNS[:2], full=True, timeout=120, request_id="batch-7")
        again = client.evaluate(BASE, DESIGNS[:2], full=True, timeout=120, request_id="batch-7")
    assert [e.result.id for e in first] == [e.result.id for e in again]


# Long enough (a few seconds) that the server is stopped while it runs.
SLOW = {
    "samples": 40,
    "seed": 5,
    "window_steps": 20,
    "task": {"t_end": 2.0},
    "uncertainty": {"model": "compare"},
}


def test_a_server_restarted_mid_evaluation_gives_the_same_bytes(start_server):
    designs = [{"task.kp": 10 + k} for k in range(3)]
    first = start_server()
    client = rmuq.Client(first.address)
    Request = rmuq.client.message("rmuq.v1.CreateEvaluationRequest")
    Study, Design, Override = (rmuq.client.message(f"rmuq.v1.{n}") for n in ("Study", "Design", "Override"))
    request = Request(
        study=Study.FromString(rmuq._native.study_to_proto(rmuq.study.to_json(SLOW))),
        designs=[Design(overrides=[Override(field="task.kp", value=str(d["task.kp"]))]) for d in designs],
    )
    names = [r.name for r in client._call(client._stub.CreateEvaluation, request).studies]
    deadline = time.monotonic() + 120
    while client.get(names[0]).steps_done == 0:
        assert time.monotonic() < deadline, "the first design never started"
        time.sleep(0.05)
    client.close()
    first.stop()
    second = start_server()
    with rmuq.Client(second.address) as client:
        results = [client.result(name, timeout=300) for name in names]
        assert client.get(names[0]).attempts >= 2, "the first design ran again after the restart"
    local = rmuq.evaluate(SLOW, designs, threads=2, full=True)
    for mine, theirs in zip(local, results):
        assert_same_result(mine.result, theirs)
        assert numbers(theirs.summary) == numbers(mine.summary)


def test_a_design_that_loses_its_samples_scores_inf_and_the_others_complete():
    # Design 1 runs the explicit step at the edge of its stability with a large
    # dispersion of M~: its random-matrix samples diverge.
    diverging = {"task.dt": 0.0055, "task.t_end": 1.0, "uncertainty.random_matrix.sigma_m": 0.9}
    designs = [{"task.kp": 20}, diverging, {"task.kd": 3}]
    batch = rmuq.evaluate(BASE, designs, threads=2)
    lost = batch[1].series["random_matrix"]
    assert lost.lost == 4 and lost.first_lost_step > 0
    assert lost.e_x_mean_integral is None and lost.e_x_std_integral is None and lost.final_e_x_mean is None
    assert batch[1].objective() == math.inf and math.isfinite(batch[1].objective(series="nominal"))
    assert batch[1].error is None, "losing samples is the design's result, not a failure"
    # The inf says which series lost how many samples from which step, and why.
    why = batch[1].why_inf()
    assert why.startswith(f"random_matrix: objective inf: 4 of 4 lost from step {lost.first_lost_step}: "), why
    assert rmuq.local.LOST_CAUSE in why and "objective inf" in repr(batch[1])
    assert batch[1].why_inf("nominal") is None and batch[0].why_inf() is None
    for kept in (batch[0], batch[2]):
        figures = kept.series["random_matrix"]
        assert figures.lost == 0 and figures.first_lost_step is None
        assert kept.objective(weight=2.0) == figures.e_x_mean_integral + 2.0 * figures.e_x_std_integral
        assert math.isfinite(kept.objective())


# A batch whose engine panics at step 3 of every uncertain series: design 0
# runs the nominal series alone, so it completes.
PANICKING_BATCH = r"""
import json, rmuq
base = {"samples": 4, "task": {"t_end": 0.2}, "uncertainty": {"model": "compare"}}
batch = rmuq.evaluate(base, [{"uncertainty.model": "nominal"}, {"task.kp": 20}], threads=2)
print(json.dumps([{"error": e.error, "series": sorted(e.series), "summary": e.summary is not None,
                   "objective": e.objective(series="nominal")} for e in batch]))
"""


def test_a_design_whose_engine_fails_is_reported_and_the_others_complete():
    outcome, took = with_injected_panic(PANICKING_BATCH)
    nominal, failed = outcome
    assert nominal["error"] is None and nominal["series"] == ["nominal"] and nominal["summary"]
    assert math.isfinite(nominal["objective"])
    assert failed["error"] == "the engine failed: injected panic at step 3", failed
    assert failed["series"] == [] and not failed["summary"]
    assert failed["objective"] == math.inf
    assert took < 30, took


def test_a_server_batch_reports_a_design_that_fails_in_the_engine(start_server):
    server = start_server(env={"RMUQ_INJECT_PANIC_AT_STEP": "3"})
    with rmuq.Client(server.address) as client:
        batch = client.evaluate(BASE, [{"uncertainty.model": "nominal"}, {"task.kp": 20}], timeout=120)
    nominal, failed = batch
    assert nominal.error is None and math.isfinite(nominal.objective(series="nominal"))
    assert "the engine failed: injected panic at step 3" in failed.error
    assert failed.objective() == math.inf and failed.series == {} and failed.summary is None
    assert failed.why_inf() == f"the design failed: {failed.error}"


def test_designs_run_until_precise_stop_on_their_own_and_their_difference_has_an_interval():
    from test_run import PRECISE

    near = [{"task.kp": 15}, {"task.kp": 15.5}]
    a, b = rmuq.evaluate(PRECISE, near, threads=2)
    counts = [e.summary["series"][1]["samples"] for e in (a, b)]
    assert all(n > 30 for n in counts), counts
    d = a.difference(b, weight=1.0)
    assert d is not None and d.common_samples == min(counts)
    assert d.estimate == a.objective(1.0) - b.objective(1.0)
    assert d.half_width > 0 and d.confidence == 0.95
    # A design against itself: every sample shared, no noise left in the difference.
    same = a.difference(a, weight=1.0)
    assert same.estimate == 0.0 and same.half_width == 0.0
    # Common random numbers are what make it narrow: the same shares out of step lose it.
    backwards = lambda buffer: np.frombuffer(buffer, dtype=np.float64)[::-1].tobytes()
    shuffled = {k: (backwards(m), backwards(s)) for k, (m, s) in b.influence.items()}
    loose = rmuq.Evaluation(design=b.design, series=b.series, summary=b.summary, result=None, influence=shuffled)
    assert d.half_width < a.difference(loose, weight=1.0).half_width / 3
    # A fixed sample count keeps no shares: no interval.
    fixed = {k: v for k, v in PRECISE.items() if k != "precision"}
    x, y = rmuq.evaluate(fixed, near, threads=2)
    assert x.difference(y) is None


def test_a_server_batch_run_until_precise_gives_the_in_process_difference(server):
    from test_run import PRECISE

    near = [{"task.kp": 15}, {"task.kp": 15.5}]
    here = rmuq.evaluate(PRECISE, near, threads=2)
    with rmuq.Client(server.address) as client:
        there = client.evaluate(PRECISE, near, timeout=120)
    for local, remote in zip(here, there):
        assert remote.summary["series"][1]["samples"] == local.summary["series"][1]["samples"]
        assert remote.influence.keys() == local.influence.keys() and remote.influence
        assert remote.influence == local.influence, "the server keeps each sample's share, bit for bit"
    d, e = here[0].difference(here[1], weight=1.0), there[0].difference(there[1], weight=1.0)
    assert e is not None and e == d
    # The shares are the summary's, not summary.json's: the dict a user reads stays small.
    assert "influence" not in json.dumps(there[0].summary)
