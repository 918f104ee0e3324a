"""Two hundred clients of one owner at once against the server's rate limit.

Every run waits out its refusals (a warning on the ``rmuq`` logger says so)
and succeeds with the same numbers, while the server's own count of
admitted requests (its ``/metrics``) stays within the limit: 25 per second
after a burst of 25 (not the default 50 and 200, which 200 Python clients,
slowed by one interpreter's lock, need not pass). The clients are made
first and then all run at once.
"""

import logging
import threading
import time
import urllib.request
from concurrent.futures import ThreadPoolExecutor

import grpc
import numpy as np
import pytest
from conftest import Server, server_binary

import rmuq
from rmuq import _rate_limit

CLIENTS = 200
BURST, RATE = 25, 25.0
ADMITTED = 'rmuq_requests_total{outcome="admitted"}'
REFUSED = 'rmuq_requests_total{outcome="rate_limited"}'
STUDY = {
    "name": "burst",
    "samples": 4,
    "seed": 7,
    "window_steps": 5,
    "task": {"t_end": 0.05, "dt": 0.005},
    "uncertainty": {"model": "random_matrix"},
}


def counter(url, name):
    with urllib.request.urlopen(url, timeout=10) as response:
        for line in response.read().decode().splitlines():
            if line.split(" ", 1)[0] == name:
                return float(line.rsplit(" ", 1)[1])
    return 0.0


@pytest.fixture
def metered(tmp_path):
    args = ["--metrics", "127.0.0.1:0", "--max-running", "4"]
    args += ["--requests-per-second-per-owner", str(RATE), "--request-burst-per-owner", str(BURST)]
    s = Server(server_binary(), tmp_path, args=args)
    yield s
    s.stop()


def test_two_hundred_clients_at_once_all_succeed_within_the_rate_limit(metered, caplog):
    scrapes, running = [], threading.Event()
    running.set()

    def scrape():
        while running.is_set():
            sent = time.monotonic()
            admitted = counter(metered.metrics, ADMITTED)
            scrapes.append((sent, time.monotonic(), admitted))
            time.sleep(0.2)

    start = threading.Barrier(CLIENTS)

    def run(_):
        with rmuq.Client(metered.tcp, token=metered.token) as client:
            start.wait(timeout=60)
            return client.run(STUDY, timeout=120)

    scraper = threading.Thread(target=scrape)
    scraper.start()
    try:
        with caplog.at_level(logging.WARNING, logger="rmuq"), ThreadPoolExecutor(CLIENTS) as pool:
            results = list(pool.map(run, range(CLIENTS), timeout=180))
    finally:
        running.clear()
        scraper.join()
    waits = [r for r in caplog.records if "(RATE_LIMITED): waiting" in r.getMessage()]
    assert waits, "no client waited: the limit was never reached, and the test shows nothing"
    assert counter(metered.metrics, REFUSED) > 0
    first = results[0].series["random_matrix"]
    for result in results[1:]:
        for stat in ("mean", "std", "p95"):
            np.testing.assert_array_equal(result.series["random_matrix"].stats["e_x"][stat], first.stats["e_x"][stat])
    for i, (sent, _, before) in enumerate(scrapes):
        for _, answered, after in scrapes[i + 1 :]:
            most = BURST + RATE * (answered - sent)
            assert after - before <= most + 1, f"{after - before} admitted in {answered - sent:.2f} s"


def test_the_backoff_grows_with_jitter_and_honours_the_servers_delay():
    assert _rate_limit.delay(0, None, 0.0) == pytest.approx(0.05)
    assert _rate_limit.delay(3, None, 0.0) == pytest.approx(0.4)
    assert _rate_limit.delay(30, None, 0.999) <= _rate_limit.MAX_DELAY
    assert _rate_limit.delay(0, 2.0, 0.5) == 2.0


def test_a_rate_limit_wait_out_of_range_is_refused():
    with pytest.raises(ValueError, match=r"rate_limit_wait: must be in \[0, 3600\]"):
        rmuq.Client("http://127.0.0.1:1", rate_limit_wait=-1)
