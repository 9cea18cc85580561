"""The studio in headless Chromium: how soon the live diagnostics appear after the last key,
and how soon the thesis deck (decks/polynomial.deck, four runs) is run and plotted after Run
is pressed. Prints figures (medians, min-max, the load average); ``--screenshots DIR`` also
writes a picture of each view (docs/img/studio_*.png).

    .venv/bin/python benchmarks/bench_studio.py [--repeat 10] [--screenshots docs/img]

Both times are measured by the page itself (``performance.now()``): the diagnostics from the
last ``input`` event to the marks drawn (the 100 ms debounce included), a run from the click
to the plot drawn (request, simulation, reply, drawing). Needs Debian's chromium and
chromium-driver and selenium (the ``test`` extra).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "studio"))

import studio_browser  # noqa: E402

from mimic.studio.api import Limits, Studio  # noqa: E402
from mimic.studio.server import StudioServer, warm_up  # noqa: E402
from mimic.studio.workspace import Workspace  # noqa: E402


def wait(driver, script, *args, timeout=60):
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout, poll_frequency=0.01).until(lambda d: d.execute_script(script, *args))


def caret(driver, line: int, column: int) -> None:
    driver.execute_script("""
        const t = document.getElementById('text'), lines = t.value.split('\\n');
        let at = 0; for (let i = 0; i < arguments[0] - 1; i++) at += lines[i].length + 1;
        t.focus(); t.setSelectionRange(at + arguments[1], at + arguments[1]);""", line, column)


def figures(label: str, values: list[float], unit: str = "ms") -> str:
    return (f"{label}: median {statistics.median(values):.0f} {unit}, min {min(values):.0f}, max {max(values):.0f} "
            f"({len(values)} times)")


def tab(driver, name: str) -> None:
    driver.find_element("css selector", f"#tabs button[data-tab='{name}']").click()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--screenshots", metavar="DIR", help="write docs/img/studio_*.png style pictures here")
    args = parser.parse_args()
    why = studio_browser.missing()
    if why:
        sys.exit(f"bench_studio: {why}")
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select

    folder = Path(tempfile.mkdtemp(prefix="studio-bench-")) / "class"
    folder.mkdir()
    shutil.copy(ROOT / "decks" / "polynomial.deck", folder / "polynomial.deck")
    studio = Studio(Workspace.open(folder, 256 * 1024), Limits(), initial="polynomial.deck")
    server = StudioServer(studio, 0, log=sys.stderr)
    warm_up(studio)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    driver = studio_browser.start_chromium()
    try:
        driver.get(server.url)
        wait(driver, "return document.body.dataset.ready === '1' && document.body.dataset.runs === '1'")
        cold = driver.execute_script("return window.studio.timings.runs[0]")
        print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} on {os.cpu_count()} cores")
        print(f"first run on opening (compile included): {cold['ms']:.0f} ms, server {1000 * cold['server_s']:.0f} ms, "
              f"simulate {1000 * cold['simulate_s']:.0f} ms")

        editor = driver.find_element("id", "text")
        for k in range(args.repeat):
            seq = driver.execute_script("return document.body.dataset.checked")
            caret(driver, 61, 40)
            editor.send_keys(Keys.BACKSPACE, "7")
            wait(driver, "return document.body.dataset.checked !== arguments[0] && document.querySelector('.mark.error')", seq)
            seq = driver.execute_script("return document.body.dataset.checked")
            editor.send_keys(Keys.BACKSPACE, "4")
            wait(driver, "return document.body.dataset.checked !== arguments[0] && !document.querySelector('.mark.error')", seq)
        checks = driver.execute_script("return window.studio.timings.checks")
        print(figures("live diagnostics, last key to marks drawn (debounce 100 ms included)", [c["ms"] for c in checks]))
        print(figures("  of which the server's check (parse, sort, summary, graph)", [c["server_ms"] for c in checks]))

        tab(driver, "run")
        Select(driver.find_element("id", "preset")).select_by_visible_text("PLO(T, XD1)")
        for k in range(args.repeat):
            done = int(driver.execute_script("return Number(document.body.dataset.runs)"))
            driver.find_element("id", "run").click()
            wait(driver, "return Number(document.body.dataset.runs) > arguments[0]", done)
        runs = driver.execute_script("return window.studio.timings.runs.slice(1)")
        print(figures("run and plot of decks/polynomial.deck (4 runs, 1604 outputs), click to plot drawn", [r["ms"] for r in runs]))
        print(figures("  of which the server (simulate, reply)", [1000 * r["server_s"] for r in runs]))
        print(figures("  of which the simulation", [1000 * r["simulate_s"] for r in runs]))
        print(f"load average {os.getloadavg()[0]:.2f} after")
        reference(studio, args.repeat)

        if args.screenshots:
            out = Path(args.screenshots)
            out.mkdir(parents=True, exist_ok=True)
            shots(driver, out, ActionChains, Keys, Select)
    finally:
        driver.quit()
        server.shutdown()
        server.server_close()


def reference(studio, repeat: int) -> None:
    """The same work in this process, at the same moment (the ratios hold on a noisy machine):
    the API's check alone, and Model.simulate of the four runs alone."""
    import time

    import mimic

    text = (ROOT / "decks" / "polynomial.deck").read_text()
    checks, sims = [], []
    model = mimic.loads(text, "polynomial.deck")
    for _ in range(repeat):
        t = time.perf_counter()
        studio.check({"text": text, "name": "polynomial.deck"})
        checks.append(1000 * (time.perf_counter() - t))
        t = time.perf_counter()
        model.simulate()
        sims.append(1000 * (time.perf_counter() - t))
    print(figures("reference, in process: the API's check of the polynomial deck", checks))
    print(figures("reference, in process: Model.simulate() of its four runs", sims))


def shots(driver, out: Path, ActionChains, Keys, Select) -> None:
    """One picture per view: run (with a slider moved over the deck's runs), diagnostics,
    sort, block graph, code, translation."""
    def save(name):
        driver.save_screenshot(str(out / f"studio_{name}.png"))
        print(f"wrote {out / f'studio_{name}.png'}")

    tab(driver, "run")
    Select(driver.find_element("id", "preset")).select_by_visible_text("PLO(T, XD1)")
    driver.find_element("id", "hold").click()
    done = int(driver.execute_script("return Number(document.body.dataset.runs)"))
    field = driver.find_element("css selector", "#values input[type=text][data-name='KMC']")
    field.clear()
    field.send_keys("20000", Keys.TAB)
    wait(driver, "return Number(document.body.dataset.runs) > arguments[0] && !window.studio.running", done)
    driver.execute_script("document.getElementById('text').scrollTop = 18 * 52")
    save("run")

    editor = driver.find_element("id", "text")
    caret(driver, 61, 40)
    editor.send_keys(Keys.BACKSPACE, "7")
    wait(driver, "return document.querySelector('.mark.error')")
    tab(driver, "sort")
    mark = driver.find_element("css selector", ".mark.error")
    ActionChains(driver).move_to_element(mark).perform()
    wait(driver, "return !document.querySelector('.editor .tip').hidden")
    save("diagnostics")
    caret(driver, 61, 40)
    editor.send_keys(Keys.BACKSPACE, "4")
    wait(driver, "return !document.querySelector('.mark.error') && window.studio.check.ok")
    driver.execute_script("document.getElementById('tab-sort').scrollTop = 560")
    save("sort")

    tab(driver, "graph")
    driver.find_element("css selector", "#graph .node[data-name='F4']").click()
    save("graph")
    tab(driver, "code")
    wait(driver, "return document.getElementById('code').textContent.length > 100")
    driver.execute_script("""const c = document.getElementById('code');
        const at = c.textContent.indexOf('def rhs_scalar'); c.scrollTop = 15 * (c.textContent.slice(0, at).split("\\n").length - 1);""")
    save("code")
    Select(driver.find_element("id", "open")).select_by_value("e:csmp/spring_mass.csmp")
    wait(driver, "return document.getElementById('dialect').textContent === 'CSMP III'")
    tab(driver, "translate")
    wait(driver, "return document.getElementById('translated').textContent.length > 0")
    save("translate")


if __name__ == "__main__":
    main()
