"""The report pages, rendered in headless Chromium (Debian's chromium and chromium-driver, which
scripts/env.sh installs): every figure loaded, the console clean, the paper's table present."""
import http.server
import pathlib
import shutil
import threading

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
import flexarm  # noqa: E402

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    assert CHROMIUM and CHROMEDRIVER, "chromium and chromedriver are missing: scripts/env.sh installs them (apt)"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def render(browser, folder):
    """Serves folder on localhost, opens its index.html; returns (images, console errors, text)."""
    handler = lambda *a, **k: _Quiet(*a, directory=str(folder), **k)  # noqa: E731
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        browser.get_log("browser")  # drop what earlier pages logged
        browser.get(f"http://127.0.0.1:{server.server_address[1]}/index.html")
        browser.execute_async_script(
            "const done = arguments[arguments.length - 1];"
            "Promise.all([...document.images].map(i => i.complete ? 0 : new Promise(r => { i.onload = i.onerror = r; })))"
            ".then(() => done(0));")
        images = browser.execute_script(
            "return [...document.images].map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0, i.naturalWidth]);")
        errors = [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
        text = browser.find_element("tag name", "body").text
    finally:
        server.shutdown()
        server.server_close()
    return images, errors, text


def test_the_checker_sees_a_missing_figure_and_a_console_error(browser, tmp_path):
    page = flexarm.Page("broken on purpose")
    page.figure("missing.png", "a figure that is not there")
    page.parts.append("<script>console.error('an error the test must see')</script>")
    page.write(tmp_path)
    images, errors, _ = render(browser, tmp_path)
    assert images == [["missing.png", False, 0]]
    assert any("an error the test must see" in e["message"] for e in errors)
    assert any("missing.png" in e["message"] for e in errors)


def test_the_study_page(browser, tmp_path):
    from study import paper_study
    assert paper_study.main(["--out", str(tmp_path), "--fmus", str(ROOT / "fmus")]) == 0
    images, errors, text = render(browser, tmp_path)
    assert errors == []
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert sorted(src for src, _, _ in images) == pngs and len(pngs) == 12  # figures 3 to 22 (pairs), the delta_2 transient, the step sweep
    assert all(loaded and width >= 600 for _, loaded, width in images), images
    # The paper's table beside ours, the gains, the communication steps.
    for needle in ("-0.038", "-0.03747", "0.835", "0.836", "-6.5e-05", "-17.6052", "largest stable step", "6.3e-06 s",
                   "Natural frequencies", "27.948592, 206.870598"):
        assert needle in text, needle


def test_a_sweep_page(browser, tmp_path, plant, controller):
    frame = flexarm.sweep({"J_h": [0.5, 1.0, 2.0]}, laws=(1, 2), stop=2.0, plant=plant, controller=controller, processes=1)
    flexarm.sweep_report(frame, tmp_path, x="J_h")
    images, errors, text = render(browser, tmp_path)
    assert errors == []
    assert len(images) == 1 and images[0][1], images
    assert (tmp_path / "sweep.csv").read_text().count("\n") == 7
    assert "6 closed-loop runs of 2 s each; 6 ran to the end, 6 stable" in text
