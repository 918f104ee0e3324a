"""The browser tests' setting: a real rmuq server that the Rust test
(client/tests/it/dashboard.rs) started with its dashboard, the `rmuq`
binary, two owners' tokens, and Debian's Chromium driven by Playwright.
Without the browser, or without any of these, the tests fail, loudly: they
never skip."""

import os
import pathlib
import subprocess

import pytest

# Debian's browser, or the one $CHROMIUM names (as ./tests/run checks).
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
# What a root container needs (no sandbox, no GPU), and no network of its own.
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def need(name):
    value = os.environ.get(name)
    if not value:
        pytest.fail(f"${name} is not set: run these tests through `cargo test -p rmuq-client --test it dashboard`",
                    pytrace=False)
    return value


class Setting:
    """The server and how each owner reaches it."""

    def __init__(self):
        self.rmuq = need("RMUQ_BIN")
        self.grpc = need("RMUQ_TEST_GRPC")
        self.dashboard = need("RMUQ_TEST_DASHBOARD")
        self.tokens = {"ann": need("RMUQ_TEST_TOKEN_ANN"), "bob": need("RMUQ_TEST_TOKEN_BOB")}
        self.shots = pathlib.Path(need("RMUQ_TEST_SCREENSHOTS"))
        self.shots.mkdir(parents=True, exist_ok=True)

    def cli(self, owner, *args):
        """`rmuq ARGS` as `owner` (by its token), its stdout."""
        env = {k: v for k, v in os.environ.items() if not k.startswith("RMUQ_")}
        env["RMUQ_TOKEN"] = self.tokens[owner]
        done = subprocess.run([self.rmuq, "--server", self.grpc, *args], env=env, capture_output=True, text=True,
                              timeout=60)
        if done.returncode != 0:
            raise AssertionError(f"rmuq {' '.join(args)} as {owner} failed: {done.stderr}")
        return done.stdout.strip()


@pytest.fixture(scope="session")
def setting():
    return Setting()


@pytest.fixture(scope="session")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"{CHROMIUM} is missing: the browser tests need Debian's chromium (apt-get install -y chromium; "
                    "./tests/run installs it)", pytrace=False)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        yield launched
        launched.close()
