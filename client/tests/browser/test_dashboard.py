"""The dashboard in a real browser (Debian's Chromium, headless, driven by
Playwright): sign in through an `rmuq ui --no-open` link, see only one's
own studies, watch a running study's band grow and cancel it, overlay two
studies, and fail to see or cancel another owner's study. Each page's
screenshot is kept (under $RMUQ_TEST_SCREENSHOTS) and its chart's is
checked to hold a drawn plot: ink, and pixels of the series' own colours."""

import base64
import re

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


def drawn(page, name, shots):
    """Saves the page's screenshot and checks its chart's canvas holds a drawn plot."""
    page.screenshot(path=str(shots / f"{name}.png"), full_page=True)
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
    setting.cli("bob", "cancel", ids["bob"])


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
    drawn(page, "study-running", setting.shots)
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
    drawn(page, "compare", setting.shots)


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
