"""The studio in a real browser (headless Debian Chromium, Selenium): the polynomial deck
opened, a typo marked where it is with its did-you-mean and fixed, a run plotted point for
point, a PAR slider re-running the deck, a CSMP example translated, a foreign page refused.

One browser and one studio for the module. Skipped with the reason when Chromium is absent,
unless MIMIC_BROWSER_TESTS=required (CI), which makes its absence a failure. The timings of
the live diagnostics and of the runs are printed (``pytest -s``); the benchmark is
``benchmarks/bench_studio.py``.
"""

from __future__ import annotations

import http.server
import threading
from pathlib import Path

import pytest

import mimic
from mimic.parse.translate import translated_text
from mimic.parse import parse_file

import studio_browser

DECKS = Path(__file__).resolve().parents[2] / "decks"
WAIT_S = 20

_why = studio_browser.missing()
if _why and studio_browser.required():
    pytest.fail(f"MIMIC_BROWSER_TESTS=required, but {_why}", pytrace=False)
pytestmark = [
    pytest.mark.skipif(_why is not None, reason=f"no browser for the studio's browser tests: {_why}"),
    pytest.mark.xdist_group("studio_browser"),  # the steps share one page, in order, on one worker
]


@pytest.fixture(scope="module")
def page(server):
    driver = studio_browser.start_chromium()
    driver.get(server.url)
    wait_for(driver, "return document.body.dataset.ready === '1' && document.body.dataset.runs === '1'")
    yield driver
    driver.quit()


def wait_for(driver, script, *args):
    """Wait until the script returns something true (the page's own state), and return it."""
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, WAIT_S, poll_frequency=0.02).until(lambda d: d.execute_script(script, *args))


def css(driver, selector):
    from selenium.webdriver.common.by import By

    return driver.find_elements(By.CSS_SELECTOR, selector)


def runs_done(driver) -> int:
    return int(driver.execute_script("return Number(document.body.dataset.runs || 0)"))


def window_points(deck: str, **values) -> list[int]:
    """Output times inside the STP window per run, from the Python API (the independent count)."""
    runs = mimic.load(DECKS / deck).simulate(**values)
    return [int(((r.t >= 0.2) & (r.t <= 0.3)).sum()) for r in runs]


def typed_at(driver, line: int, column: int) -> None:
    """Put the caret after ``column`` of ``line`` in the editor."""
    driver.execute_script("""
        const t = document.getElementById('text'), lines = t.value.split('\\n');
        let at = 0; for (let i = 0; i < arguments[0] - 1; i++) at += lines[i].length + 1;
        t.focus(); t.setSelectionRange(at + arguments[1], at + arguments[1]);""", line, column)


def test_the_studio_opens_on_the_polynomial_deck_checked_and_run(page):
    assert page.find_element("id", "name").get_attribute("value") == "polynomial.deck"
    assert page.find_element("id", "dialect").text == "MIMIC · card form"
    assert page.find_element("id", "diag-count").text == "0 error(s), 2 warning(s)"
    assert len(css(page, ".gutter .ln")) == len((DECKS / "polynomial.deck").read_text().splitlines()) + 1
    assert css(page, ".mark.warning[data-line='19']")


def test_a_typo_is_marked_on_its_line_with_its_did_you_mean(page):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    checked = page.execute_script("return document.body.dataset.checked")
    typed_at(page, 61, 40)  # after the 4 of FSW(DCF-XD,0.0,0.0,FD4)
    page.find_element("id", "text").send_keys(Keys.BACKSPACE, "7")
    wait_for(page, "return document.body.dataset.checked !== arguments[0] && document.querySelector('.mark.error')", checked)
    (mark,) = css(page, ".mark.error")
    assert (mark.get_attribute("data-line"), mark.get_attribute("data-column")) == ("61", "38")
    assert mark.text == "FD7" and mark.get_attribute("data-suggestion") == "FD4"
    assert "error" in css(page, ".gutter .ln[data-line='61']")[0].get_attribute("class")
    assert "61:38 error FD7 is used but never defined; did you mean FD4?" in page.find_element("id", "diag-list").text
    ActionChains(page).move_to_element(mark).perform()  # the mouse over the mark, through the textarea
    tip = page.find_element("css selector", ".editor .tip")
    wait_for(page, "return !document.querySelector('.editor .tip').hidden")
    assert "did you mean FD4?" in tip.text
    checks = page.execute_script("return window.studio.timings.checks")
    print(f"\nlive diagnostics: {checks[-1]['ms']:.0f} ms from the last key to the marks drawn "
          f"(server {checks[-1]['server_ms']:.0f} ms, debounce 100 ms)")


def test_fixing_the_typo_clears_the_mark(page):
    from selenium.webdriver.common.keys import Keys

    page.find_element("id", "text").send_keys(Keys.BACKSPACE, "4")
    wait_for(page, "return !document.querySelector('.mark.error') && window.studio.check.errors === 0")
    assert page.find_element("id", "diag-count").text == "0 error(s), 2 warning(s)"


def plotted(page) -> list[dict]:
    return page.execute_script("""return [...document.querySelectorAll('#plot g.series')].map(g => ({
        label: g.dataset.label, points: Number(g.dataset.points),
        drawn: [...g.querySelectorAll('polyline')].reduce((n, p) => n + p.points.numberOfItems, 0),
        first: g.querySelector('polyline') ? g.querySelector('polyline').getAttribute('points') : ''}))""")


def test_a_run_draws_every_output_point_of_every_run(page):
    from selenium.webdriver.support.ui import Select

    page.find_element("css selector", "#tabs button[data-tab='run']").click()
    before = runs_done(page)
    page.find_element("id", "run").click()
    wait_for(page, "return Number(document.body.dataset.runs) > arguments[0]", before)
    Select(page.find_element("id", "preset")).select_by_visible_text("PLO(T, XD1)")
    series = plotted(page)
    assert [s["label"] for s in series] == ["KMC=2000", "KMC=5000", "KMC=10000", "KMC=50000"]
    expected = window_points("polynomial.deck")
    assert [s["points"] for s in series] == [s["drawn"] for s in series] == expected == [101] * 4
    page.find_element("id", "window").click()  # the whole run, not only the STP window
    assert [s["drawn"] for s in plotted(page)] == [len(r.t) for r in mimic.load(DECKS / "polynomial.deck").simulate()]
    page.find_element("id", "window").click()
    assert css(page, "#plot line.event") and len(css(page, "#stats tr")) == 5
    png = page.execute_async_script("""const done = arguments[arguments.length - 1];
        MimicPlot.toPNG(document.getElementById('plot'), (blob) => blob.arrayBuffer().then((b) =>
            done({type: blob.type, size: blob.size, magic: Array.from(new Uint8Array(b).slice(1, 4))})));""")
    assert png["type"] == "image/png" and png["size"] > 10_000 and bytes(png["magic"]) == b"PNG"
    page.find_element("css selector", "details.printed summary").click()
    wait_for(page, "return document.getElementById('listing').textContent.includes('RUN 4 OF 4')")
    runs = page.execute_script("return window.studio.timings.runs")
    print(f"\nrun and plot of the polynomial deck (4 runs): {runs[-1]['ms']:.0f} ms "
          f"(server {1000 * runs[-1]['server_s']:.0f} ms, of which simulate {1000 * runs[-1]['simulate_s']:.0f} ms)")


def test_moving_a_par_slider_re_runs_the_deck_and_the_plot_changes(page):
    from selenium.webdriver.common.action_chains import ActionChains

    before_runs, before = runs_done(page), plotted(page)
    slider = page.find_element("css selector", "#values input[type=range][data-name='KMC']")
    ActionChains(page).click_and_hold(slider).move_by_offset(60, 0).release().perform()
    wait_for(page, "return Number(document.body.dataset.runs) > arguments[0] && !window.studio.running", before_runs)
    field = page.find_element("css selector", "#values input[type=text][data-name='KMC']")
    kmc = float(field.get_attribute("value"))
    assert kmc not in (2000.0, 5000.0, 10000.0, 50000.0) and 500 < kmc < 500000
    (after,) = plotted(page)
    assert after["label"] == f"KMC={kmc:g}" and after["first"] not in [b["first"] for b in before]
    assert after["points"] == window_points("polynomial.deck", KMC=kmc)[0]
    # The statistics table is drawn anew after the plot: read in the page (an element found
    # from here can be replaced before its text is read), until it shows the run's steps.
    steps = mimic.load(DECKS / "polynomial.deck").simulate(KMC=kmc)[0].stats["steps"]
    wait_for(page, "const cell = document.querySelector('#stats tr:nth-child(2) td:nth-child(3)');"
                   "return cell !== null && Number(cell.textContent) === arguments[0]", steps)


def test_a_csmp_example_opens_and_translates_to_mimic_side_by_side(page):
    from selenium.webdriver.support.ui import Select

    Select(page.find_element("id", "open")).select_by_value("e:csmp/lag.csmp")
    wait_for(page, "return document.getElementById('dialect').textContent === 'CSMP III'")
    assert css(page, ".hl .t-kw") and page.find_element("id", "name").get_attribute("value") == "lag.csmp"
    page.find_element("css selector", "#tabs button[data-tab='translate']").click()
    wait_for(page, "return document.getElementById('translated').textContent.length > 0")
    assert page.find_element("id", "translate-direction").text == "CSMP III → MIMIC"
    expected = translated_text(parse_file(DECKS / "csmp" / "lag.csmp"), "mimic")[0]
    assert page.execute_script("return document.getElementById('translated').textContent") == expected
    page.find_element("id", "translate-open").click()
    wait_for(page, "return document.getElementById('dialect').textContent.startsWith('MIMIC') && window.studio.check.ok")
    assert page.find_element("id", "name").get_attribute("value") == "lag.deck"


class _ForeignPage(http.server.BaseHTTPRequestHandler):
    def do_GET(self):
        body = b"<!DOCTYPE html><title>another site</title><p>elsewhere</p>"
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


def test_a_page_of_another_site_cannot_post_to_the_studio(page, server, folder):
    foreign = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _ForeignPage)
    threading.Thread(target=foreign.serve_forever, daemon=True).start()
    try:
        page.get(f"http://127.0.0.1:{foreign.server_address[1]}/")
        outcome = page.execute_async_script("""
            const done = arguments[arguments.length - 1], api = arguments[0], token = arguments[1];
            const body = JSON.stringify({name: 'planted.deck', text: '/PLANTED'});
            const results = {};
            fetch(api, {method: 'POST', headers: {'Content-Type': 'application/json', 'X-Mimic-Token': token}, body})
              .then(r => { results.cors = 'answered ' + r.status; }, e => { results.cors = 'refused: ' + e.name; })
              .then(() => fetch(api, {method: 'POST', mode: 'no-cors', headers: {'Content-Type': 'text/plain'}, body}))
              .then(r => { results.blind = 'sent'; }, e => { results.blind = 'refused: ' + e.name; })
              .then(() => done(results));""", f"http://127.0.0.1:{server.port}/api/save", server.token)
    finally:
        foreign.shutdown()
        foreign.server_close()
    assert outcome["cors"] == "refused: TypeError"  # the preflight got no permission
    assert not (folder / "planted.deck").exists()
    origin = f"Origin http://127.0.0.1:{foreign.server_address[1]}"
    assert "refused OPTIONS /api/save" in server.log.text
    assert f"refused POST /api/save: a request from another site ({origin})" in server.log.text
