"""A real headless Chromium for the dashboard's browser tests (Debian's chromium and
chromium-driver, installed by scripts/bootstrap.sh when run as root)."""

import shutil
import tempfile

import pytest


def chromium_driver():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    driver_path, browser_path = shutil.which("chromedriver"), shutil.which("chromium")
    if driver_path is None or browser_path is None:
        pytest.skip(
            "Debian's chromium and chromium-driver are not installed (scripts/bootstrap.sh installs them as root)"
        )
    options = webdriver.ChromeOptions()
    options.binary_location = browser_path
    for flag in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--window-size=1400,900",
    ):
        options.add_argument(flag)  # fmt: skip
    options.add_argument(f"--user-data-dir={tempfile.mkdtemp(prefix='liftnav-chromium-')}")
    return webdriver.Chrome(service=Service(driver_path), options=options)
