"""Fixtures of the package's tests: a real rmuq server, started and stopped per module.

The server is the ``rmuq-server`` binary named by ``$RMUQ_SERVER_BIN`` (the
Rust test that runs this suite sets it), with its database and its Unix
socket in a temporary directory (the caller is known by its OS user: no
token) and a TCP listener on a loopback port the system chooses, for which
one bearer token is created in the database before the server starts. Its
first lines on stdout name the addresses it took. Without the binary the
server tests fail loudly: they never skip.
"""

import os
import pathlib
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
TOKEN_OWNER = "python-tests"


class Server:
    """``address``: ``unix:///...``; ``tcp``: ``http://127.0.0.1:PORT``; ``token``: a bearer token for ``tcp``;
    ``metrics``: ``http://127.0.0.1:PORT/metrics`` when ``args`` ask for it (``--metrics``), else None."""

    def __init__(self, binary, directory, env=None, args=()):
        db = str(directory / "server.db")
        made = subprocess.run(
            [binary, "token", "create", "--owner", TOKEN_OWNER, "--db", db], capture_output=True, text=True, timeout=60
        )
        if made.returncode != 0:
            raise RuntimeError(f"rmuq-server token create failed: {made.stderr}")
        self.token = made.stdout.strip()
        self.process = subprocess.Popen(
            [binary, "--socket", str(directory / "rmuq.sock"), "--listen", "127.0.0.1:0", "--db", db, "--threads", "2"]
            + list(args),
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=None if env is None else {**os.environ, **env},
        )
        lines = [self.process.stdout.readline() for _ in range(2)]
        if not all("listening on" in line for line in lines):
            self.process.kill()
            raise RuntimeError(f"rmuq-server did not start: {lines!r}")
        self.metrics = self.process.stdout.readline().strip().rsplit(" ", 1)[-1] if "--metrics" in args else None
        addresses = [line.strip().rsplit(" ", 1)[-1] for line in lines]
        self.address = next(a for a in addresses if a.startswith("unix://"))
        self.tcp = next(a for a in addresses if a.startswith("http://"))

    def stop(self):
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def server_binary():
    binary = os.environ.get("RMUQ_SERVER_BIN")
    if not binary or not os.path.isfile(binary):
        pytest.fail("set RMUQ_SERVER_BIN to the rmuq-server binary (cargo test -p rmuq-server does)", pytrace=False)
    return binary


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = Server(server_binary(), tmp_path_factory.mktemp("server"))
    yield s
    s.stop()


@pytest.fixture
def start_server(tmp_path):
    """Starts servers on one directory (so one database), with ``env`` added to
    their environment, and stops them at the end of the test."""
    started = []

    def start(env=None):
        started.append(Server(server_binary(), tmp_path, env))
        return started[-1]

    yield start
    for s in started:
        s.stop()


@pytest.fixture
def python():
    return sys.executable
