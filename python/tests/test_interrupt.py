"""Ctrl-C during an in-process run stops the engine promptly and raises KeyboardInterrupt."""

import os
import signal
import subprocess
import sys
import time

CHILD = r"""
import sys, time
import rmuq
study = {"samples": 2000, "task": {"t_end": 60.0}, "window_steps": 20,
         "uncertainty": {"model": "random_matrix", "random_matrix": {"sigma_m": 0.1, "sigma_c": 0.1, "sigma_e": 0.1}}}
print("running", flush=True)
started = time.monotonic()
try:
    rmuq.run(study, threads=2)
    print("finished", flush=True)
except KeyboardInterrupt:
    print(f"interrupted after {time.monotonic() - started:.3f}", flush=True)
"""


def test_sigint_stops_a_long_run_with_keyboard_interrupt():
    child = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "running"
        # Let the engine start its first windows, then interrupt.
        time.sleep(1.0)
        sent = time.monotonic()
        os.kill(child.pid, signal.SIGINT)
        out, _ = child.communicate(timeout=30)
        stopped = time.monotonic() - sent
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert out.startswith("interrupted"), out
    assert child.returncode == 0
    # The whole study takes minutes; a window of 20 steps of 2,000 samples takes
    # a fraction of a second even on a loaded machine.
    assert stopped < 10.0, stopped
