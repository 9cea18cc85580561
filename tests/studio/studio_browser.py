"""Headless Debian Chromium driven by Selenium, for the studio's browser tests and benchmark.

Selenium with Debian's ``chromium-driver`` rather than Playwright: the driver and the browser
come from one Debian source package at one version, so they always match, and Selenium is a
pure-Python wheel that downloads nothing (Playwright's Python package ships a Node.js driver
and expects browsers of its own build, which this machine cannot fetch).
"""

from __future__ import annotations

import os
import shutil
import tempfile

CHROMIUM = ("chromium", "chromium-browser")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
         "--window-size=1500,950")


def missing() -> str | None:
    """Why a browser session cannot start here, or None."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[test]')"
    if not any(shutil.which(c) for c in CHROMIUM):
        return "chromium is not installed (apt-get install -y chromium chromium-driver)"
    if not shutil.which("chromedriver"):
        return "chromedriver is not installed (apt-get install -y chromium-driver)"
    return None


def start_chromium():
    """A Selenium driver of headless Chromium with a fresh profile (removed by ``quit``)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="mimic-studio-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = next(shutil.which(c) for c in CHROMIUM if shutil.which(c))
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    driver.set_script_timeout(30)
    quit_driver = driver.quit

    def quit_and_clean():
        try:
            quit_driver()
        finally:
            shutil.rmtree(profile, ignore_errors=True)

    driver.quit = quit_and_clean
    return driver


def required() -> bool:
    """MIMIC_BROWSER_TESTS=required (as CI sets it): a missing browser fails the tests."""
    return os.environ.get("MIMIC_BROWSER_TESTS", "").strip().lower() == "required"
