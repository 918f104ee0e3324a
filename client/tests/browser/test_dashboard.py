"""The dashboard in a real browser (Debian's Chromium, headless, driven by
Playwright): sign in through an `rmuq ui --no-open` link and through the
token form, sign out (which ends the session for every tab), see only
one's own studies, watch a running study's band grow and cancel it, see a
study opened while queued fill itself, follow a run until precise through
its pilot and check points to each series' samples, read every axis's
unit, overlay two studies with bands and a key that tells study from
series, save a chart, and fail to see or cancel another owner's study.
Each page's screenshot is kept (under $RMUQ_TEST_SCREENSHOTS) and its
chart's is checked to hold a drawn plot: ink, and pixels of the series' own
colours. With $RMUQ_DOCS_FIGURES set (a folder: docs/figures), the
screenshots the docs show are written there too."""

import base64
import os
import pathlib
import re
import shutil

import pytest

# The series' colours on the charts (app.js COLORS): nominal, parametric, random_matrix.
SERIES = [(60, 63, 66), (31, 95, 191), (192, 57, 43)]

# Reads a PNG's pixels in a blank page (the browser decodes it): the share
# of inked pixels (not white or near it), their distinct colours, and the
# pixels near a series' colour (lines are antialiased).
PIXELS = """async ([png, series]) => {
    const image = new Image();
    image.src = "data:image/png;base64," + png;
    await image.decode();
    const canvas = document.createElement("canvas");
    [canvas.width, canvas.height] = [image.width, image.height];
    const context = canvas.getContext("2d");
    context.drawImage(image, 0, 0);
    const d = context.getImageData(0, 0, canvas.width, canvas.height).data;
    let ink = 0, near = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
        const [r, g, b] = [d[i], d[i + 1], d[i + 2]];
        if (Math.min(r, g, b) < 235) { ink++; colours.add((r << 16) | (g << 8) | b); }
        if (series.some(([R, G, B]) => Math.abs(r - R) + Math.abs(g - G) + Math.abs(b - B) < 60)) near++;
    }
    return [ink / (d.length / 4), colours.size, near];
}"""

TINY = """
name = "{name}"
samples = 6
seed = {seed}
window_steps = 10
[task]
t_end = 0.3
[uncertainty]
model = "compare"
[uncertainty.calibration]
samples = 6
"""

# Long enough to be watched for seconds, in windows of a fraction of a second.
LONG = """
name = "{name}"
samples = 3000
seed = 9
window_steps = 10
[task]
t_end = 6.0
[uncertainty]
model = "compare"
[uncertainty.calibration]
samples = 3000
"""


def drawn(page, name, shots, docs=None):
    """Saves the page's screenshot (also as docs/figures/`docs` when asked)
    and checks its chart's canvas holds a drawn plot."""
    page.screenshot(path=str(shots / f"{name}.png"), full_page=True)
    if docs and os.environ.get("RMUQ_DOCS_FIGURES"):
        shutil.copy(shots / f"{name}.png", pathlib.Path(os.environ["RMUQ_DOCS_FIGURES"]) / docs)
    canvas = page.locator("#chart canvas").first.screenshot()
    (shots / f"{name}-chart.png").write_bytes(canvas)
    blank = page.context.new_page()
    share, colours, lines = blank.evaluate(PIXELS, [base64.b64encode(canvas).decode(), SERIES])
    blank.close()
    assert share > 0.005 and colours > 20, f"{name}: the chart's canvas is blank ({share:.4f} inked, {colours} colours)"
    assert lines > 200, f"{name}: no series is drawn on the chart ({lines} pixels of a series' colour)"


@pytest.fixture(scope="module")
def studies(setting, tmp_path_factory):
    files = tmp_path_factory.mktemp("studies")

    def submit(owner, name, text):
        path = files / f"{name}.toml"
        path.write_text(text)
        return setting.cli(owner, "submit", str(path))

    ids = {
        "a": submit("ann", "tiny-a", TINY.format(name="tiny a", seed=1)),
        "b": submit("ann", "tiny-b", TINY.format(name="tiny b", seed=2)),
        "long": submit("ann", "long", LONG.format(name="ann long")),
        "bob": submit("bob", "bobs", LONG.format(name="bob long")),
    }
    yield ids
    # Bob's study would run on for a minute; the server's stop ends it anyway.
    try:
        setting.cli("bob", "cancel", ids["bob"])
    except AssertionError as e:
        if "has already finished" not in str(e):
            raise


@pytest.fixture(scope="module")
def page(setting, browser, studies):
    link = setting.cli("ann", "-q", "ui", "--no-open")
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+/login\?code=[0-9a-f]{64}", link), link
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    page.set_default_timeout(30_000)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(link)
    page.wait_for_url(setting.dashboard + "/")
    yield page
    context.close()
    assert not errors, f"script errors on the pages: {errors}"


def test_the_link_signs_in_and_the_queue_lists_only_ones_own_studies(page, studies, setting):
    page.wait_for_selector(f"#queue tr[data-id='{studies['long']}']")
    assert "ann" in page.inner_text("#me")
    listed = page.eval_on_selector_all("#queue tbody tr", "rows => rows.map(r => r.dataset.id)")
    assert set(listed) == {studies["a"], studies["b"], studies["long"]}, listed
    owners = page.eval_on_selector_all("#owner-filter option", "os => os.map(o => o.value)")
    assert "bob" not in owners
    page.screenshot(path=str(setting.shots / "queue.png"), full_page=True)


def test_a_running_studys_band_grows_and_its_owner_cancels_it(page, studies, setting):
    page.goto(f"{setting.dashboard}/studies/{studies['long']}")
    page.wait_for_function("() => document.querySelector('[data-fact=state]')?.textContent === 'running'")
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.points) > 0")
    before = int(page.get_attribute("#chart", "data-points"))
    drawn(page, "study-running", setting.shots, docs="dashboard-study-running.png")
    # Live windows are appended: the chart gains points without a reload.
    page.wait_for_function(f"() => Number(document.querySelector('#chart').dataset.points) > {before} + 20")
    drawn(page, "study-grown", setting.shots)
    page.click("button[data-action=cancel]")
    page.wait_for_function("() => document.querySelector('[data-fact=state]')?.textContent === 'cancelled'")
    assert "cancelled" in setting.cli("ann", "status", studies["long"])
    page.screenshot(path=str(setting.shots / "study-cancelled.png"), full_page=True)


def test_two_studies_overlay_on_one_chart_with_a_legend_naming_each(page, studies, setting):
    page.goto(f"{setting.dashboard}/")
    for key in ["a", "b"]:
        row = f"#queue tr[data-id='{studies[key]}']"
        page.wait_for_selector(f"{row}[data-state=succeeded]")
        page.check(f"{row} input[type=checkbox]")
    page.click("#compare")
    page.wait_for_url(re.compile(r".*/compare\?ids=.*"))
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.points) > 0")
    legend = page.inner_text("#chart .u-legend")
    for key, name in [("a", "tiny a"), ("b", "tiny b")]:
        assert f"study {studies[key]} {name} · parametric" in legend, legend
    # Bands by default, and a key that tells study (colour) from series (dash).
    assert page.input_value("#band") == "p05_p95"
    assert "band=p05_p95" in page.url and "metric=dev_x" in page.url, page.url
    keys = page.eval_on_selector_all("#chart .keys .key", "ks => ks.map(k => k.textContent)")
    for key, name in [("a", "tiny a"), ("b", "tiny b")]:
        assert f"study {studies[key]} {name}" in keys, keys
    assert {"nominal (solid)", "parametric (dashed)", "random_matrix (dotted)"} <= set(keys), keys
    dashes = page.eval_on_selector_all("#chart .keys .key line", "ls => ls.map(l => l.getAttribute('stroke-dasharray'))")
    assert len({d for d in dashes if d}) == 2, f"parametric and random_matrix dash apart: {dashes}"
    assert page.get_attribute("#chart", "data-y-label") == "dev_x [m]"
    drawn(page, "compare", setting.shots, docs="dashboard-compare.png")


def test_another_owners_study_can_be_neither_seen_nor_cancelled(page, studies, setting):
    theirs = studies["bob"]
    page.goto(f"{setting.dashboard}/studies/{theirs}")
    page.wait_for_function("() => document.querySelector('#message').textContent !== ''")
    assert f"no study studies/{theirs}" in page.inner_text("#message")
    page.screenshot(path=str(setting.shots / "not-found.png"), full_page=True)
    answer = page.evaluate(f"""async () => {{
        const r = await fetch('/api/studies/{theirs}/cancel', {{ method: 'POST' }});
        return [r.status, (await r.json()).reason];
    }}""")
    assert answer == [404, "STUDY_NOT_FOUND"], answer
    status = setting.cli("bob", "status", theirs)
    assert re.search(r"state: (queued|running)", status), status


def test_without_a_session_only_the_login_page_is_served(browser, setting):
    context = browser.new_context()
    page = context.new_page()
    page.goto(f"{setting.dashboard}/")
    assert page.url == f"{setting.dashboard}/login"
    assert "rmuq ui" in page.inner_text("main")
    assert page.request.get(f"{setting.dashboard}/api/studies").status == 401
    context.close()


# A run until precise of the paper's robot on a short task: a pilot of 40
# samples, then blocks of 20 towards a target no series reaches, so that
# each goes on to its budget of 300 through every check point.
PRECISE = """
name = "{name}"
samples = 40
seed = 11
window_steps = 10
[mechanism]
kind = "prrr3"
[task]
z0 = [0.3, 0.3, 0.0, 0.05]
z_end = [0.4, 0.4, 0.0, 0.05]
t_end = 0.6
dt = 0.005
trajectory = "quintic"
duration = 0.4
kp = [15, 15, 15, 15]
kd = [5, 5, 5, 5]
[uncertainty]
model = "compare"
[uncertainty.calibration]
samples = 40
[precision]
metric = "e_x"
absolute = 1e-9
relative = 1e-9
t = [0.3, 0.6]
block = 20
max_samples = 300
"""


@pytest.fixture(scope="module")
def submit(setting, tmp_path_factory):
    files = tmp_path_factory.mktemp("more")

    def submit(name, text):
        path = files / f"{name}.toml"
        path.write_text(text)
        return setting.cli("ann", "submit", str(path))

    return submit


class Held:
    """Two long studies that fill the server's slots (with bob's), so that
    a study submitted next waits in the queue until they are cancelled."""

    def __init__(self, setting, submit):
        self.setting = setting
        self.ids = [submit(f"hold-{k}", LONG.format(name=f"hold {k}")) for k in range(2)]

    def release(self):
        for id in self.ids:
            self.setting.cli("ann", "cancel", id)


def fact(page, name):
    return page.inner_text(f"[data-fact={name}]")


def test_the_token_form_signs_in_and_sign_out_ends_the_session_in_every_tab(browser, setting):
    context = browser.new_context()
    page = context.new_page()
    page.goto(f"{setting.dashboard}/login")
    page.fill("input[name=token]", setting.tokens["ann"])
    page.click("form button[type=submit]")
    page.wait_for_url(setting.dashboard + "/")
    page.wait_for_selector("#queue")
    assert "ann" in page.inner_text("#me")
    other = context.new_page()
    other.goto(f"{setting.dashboard}/")
    other.wait_for_selector("#queue")
    cookies = context.cookies()
    assert [c["name"] for c in cookies] == ["rmuq_session"], cookies
    page.click("text=Sign out")
    page.wait_for_url(f"{setting.dashboard}/login")
    # The other tab is signed out too: its next request goes to the login page.
    other.reload()
    assert other.url == f"{setting.dashboard}/login"
    # And the old cookie, brought back by hand, opens nothing: the server ended the session.
    stale = browser.new_context()
    stale.add_cookies(cookies)
    assert stale.request.get(f"{setting.dashboard}/api/me").status == 401
    again = stale.new_page()
    again.goto(f"{setting.dashboard}/")
    assert again.url == f"{setting.dashboard}/login"
    stale.close()
    context.close()


def test_a_study_opened_while_queued_fills_itself_when_it_succeeds(page, setting, submit):
    held = Held(setting, submit)
    waiting = submit("waiting", TINY.format(name="waiting", seed=3))
    page.goto(f"{setting.dashboard}/studies/{waiting}")
    page.wait_for_function("() => document.querySelector('[data-fact=state]')?.textContent === 'queued'")
    held.release()
    page.wait_for_function("() => document.querySelector('[data-fact=state]')?.textContent === 'succeeded'")
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.points) > 0")
    boxes = page.eval_on_selector_all("#series input", "bs => bs.map(b => [b.value, b.checked])")
    assert [name for name, _ in boxes] == ["nominal", "parametric", "random_matrix"], boxes
    assert all(checked for _, checked in boxes), f"every series ticked without a reload: {boxes}"
    page.wait_for_selector("#summary-series")
    drawn(page, "study-filled", setting.shots)


def test_the_default_view_shows_the_spread_with_units_and_a_link_reproduces_it(page, setting, studies):
    page.goto(f"{setting.dashboard}/studies/{studies['a']}")
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.points) > 0")
    assert (page.input_value("#metric"), page.input_value("#band")) == ("dev_x", "p05_p95")
    assert "metric=dev_x" in page.url and "band=p05_p95" in page.url, page.url
    assert page.get_attribute("#chart", "data-y-label") == "dev_x [m]"
    assert page.get_attribute("#chart", "data-x-label") == "t [s]"
    assert page.get_attribute("#sigma-chart", "data-y-label") == "dispersion σ [-]"
    # Every metric's axis says its unit.
    for option in page.eval_on_selector_all("#metric option", "os => os.map(o => [o.value, o.textContent])"):
        assert re.search(r"\[.+\]$", option[1]), f"{option[0]}: no unit in {option[1]!r}"
    # σ_M and σ_g (and every other pair) drawn in colours far apart.
    colours = page.evaluate("() => SIGMAS.map(s => s.stroke)")
    rgb = [tuple(int(c[i:i + 2], 16) for i in (1, 3, 5)) for c in colours]
    apart = min(sum(abs(a - b) for a, b in zip(x, y)) for i, x in enumerate(rgb) for y in rgb[i + 1:])
    assert apart > 120, f"two dispersions look alike: {colours}"
    # A link reproduces a view.
    page.goto(f"{setting.dashboard}/studies/{studies['a']}?metric=e_phi&band=min_max&centre=p50&hide=nominal")
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.points) > 0")
    assert [page.input_value(s) for s in ["#metric", "#band", "#centre"]] == ["e_phi", "min_max", "p50"]
    assert page.get_attribute("#chart", "data-y-label") == "e_φ [rad]"
    boxes = page.eval_on_selector_all("#series input", "bs => bs.map(b => [b.value, b.checked])")
    assert boxes == [["nominal", False], ["parametric", True], ["random_matrix", True]], boxes


def test_the_summary_reads_as_numbers_within_the_page(page, setting, studies):
    page.goto(f"{setting.dashboard}/studies/{studies['b']}")
    page.wait_for_selector("#summary-metrics")
    text = page.inner_text("#summary")
    assert "[object Object]" not in text, text
    assert "dev_x [m]" in page.inner_text("#summary-metrics")
    wide = page.evaluate("() => [document.documentElement.scrollWidth, window.innerWidth]")
    assert wide[0] <= wide[1], f"the page is wider than the window: {wide}"
    drawn(page, "study-finished", setting.shots, docs="dashboard-study.png")


def test_a_saved_chart_has_its_title_key_and_units(page, setting, studies):
    page.goto(f"{setting.dashboard}/studies/{studies['b']}")
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.points) > 0")
    with page.expect_download() as download:
        page.click("#save-chart")
    png = pathlib.Path(download.value.path()).read_bytes()
    (setting.shots / "saved-chart.png").write_bytes(png)
    size = page.evaluate("""async (png) => {
        const image = new Image();
        image.src = "data:image/png;base64," + png;
        await image.decode();
        const canvas = document.createElement("canvas");
        [canvas.width, canvas.height] = [image.width, image.height];
        const context = canvas.getContext("2d");
        context.drawImage(image, 0, 0);
        const ink = (y0, y1) => {
            const d = context.getImageData(0, y0, image.width, y1 - y0).data;
            let n = 0;
            for (let i = 0; i < d.length; i += 4) if (Math.min(d[i], d[i + 1], d[i + 2]) < 128) n++;
            return n;
        };
        return [image.width, image.height, ink(0, 30), ink(image.height - 40, image.height)];
    }""", base64.b64encode(png).decode())
    canvas = page.evaluate("() => { const c = document.querySelector('#chart canvas'); return [c.width, c.height]; }")
    assert size[0] == canvas[0] and size[1] > canvas[1] + 40, f"no room for a title and key: {size} vs {canvas}"
    assert size[2] > 100, f"no title above the chart ({size[2]} dark pixels)"
    assert size[3] > 100, f"no key below the chart ({size[3]} dark pixels)"


def test_a_run_until_precise_shows_its_pilot_and_checks_live_then_each_series_samples(page, setting, submit):
    held = Held(setting, submit)
    precise = submit("precise", PRECISE.format(name="precise"))
    page.goto(f"{setting.dashboard}/studies/{precise}")
    page.wait_for_function("() => document.querySelector('[data-fact=state]')?.textContent === 'queued'")
    held.release()
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.pilotPoints) > 0")
    page.wait_for_selector("#checks li")
    if page.get_attribute("#chart", "data-pilot") == "1":
        drawn(page, "precise-running", setting.shots)
    first = page.inner_text("#checks li")
    assert re.match(r"check 1 of \d+: parametric \d+ samples, e_x mean ±", first), first
    page.wait_for_function("() => document.querySelector('[data-fact=state]')?.textContent === 'succeeded'")
    page.wait_for_selector("#precise-final")
    rows = page.eval_on_selector_all("#precise-final tbody tr", "rs => rs.map(r => [...r.cells].map(c => c.textContent))")
    assert [r[0] for r in rows] == ["parametric", "random_matrix"], rows
    for series, samples, why, level in rows:
        assert int(samples) > 40, f"{series} went past the pilot: {samples}"
        assert re.fullmatch(r"(reached the target|stopped by the budget \(max_samples\)) at check \d+ of \d+.*", why), why
        assert "confidence spent over" in level, level
    samples = fact(page, "samples")
    assert samples == f"pilot 40; parametric {rows[0][1]}, random_matrix {rows[1][1]}", samples
    assert page.get_attribute("#chart", "data-pilot") == "", "the final statistics replace the preview"
    page.wait_for_function("() => Number(document.querySelector('#chart')?.dataset.points) > 0")
    drawn(page, "precise-finished", setting.shots, docs="dashboard-precise.png")


def test_deleting_a_study_on_its_page_goes_back_to_the_queue_and_says_so(page, setting, submit):
    doomed = submit("doomed", TINY.format(name="doomed", seed=4))
    page.goto(f"{setting.dashboard}/studies/{doomed}")
    page.wait_for_function("() => document.querySelector('[data-fact=state]')?.textContent === 'succeeded'")
    page.once("dialog", lambda dialog: dialog.accept())
    page.click("button[data-action=delete]")
    page.wait_for_url(setting.dashboard + "/")
    page.wait_for_selector("#queue")
    assert page.inner_text("#message") == f"Deleted study {doomed} (doomed) and its results."
    assert not page.query_selector(f"#queue tr[data-id='{doomed}']")
