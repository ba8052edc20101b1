"""Headless Chromium for the review tests: the system's browser (no download), every request
to a host other than this machine blocked and recorded, screenshots kept as artefacts."""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlparse

import pytest

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(os.environ.get("DRIVELAKE_TEST_ARTIFACTS") or REPO / "test-artifacts") / "browser"
FLAGS = ["--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
LOCAL_HOSTS = {"127.0.0.1", "localhost"}


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if not path:
        pytest.skip("no system Chromium (Debian package chromium; .ci/run installs it)")
    return path


def is_local(url: str) -> bool:
    parsed = urlparse(url)
    return parsed.scheme in ("data", "blob", "about") or parsed.hostname in LOCAL_HOSTS


@contextmanager
def page(width: int = 1400, height: int = 900):
    """(page, outside): `outside` lists every non-local URL the page tried (all blocked)."""
    from playwright.sync_api import sync_playwright

    exe = chromium()
    outside: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=FLAGS)
        try:
            tab = browser.new_page(viewport={"width": width, "height": height})

            def gate(route):
                if is_local(route.request.url):
                    route.continue_()
                else:
                    outside.append(route.request.url)
                    route.abort()

            tab.route("**/*", gate)
            yield tab, outside
        finally:
            browser.close()


def screenshot(tab, name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    tab.screenshot(path=str(path))
    return path
