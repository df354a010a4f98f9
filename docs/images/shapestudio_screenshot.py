"""Regenerate docs/images/shapestudio.png: the page with the shipped samples, in Debian's Chromium.

    python docs/images/shapestudio_screenshot.py
"""

import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

import shapemaps.studio as studio

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main():
    server = studio.serve_in_thread(studio.studio_from_files(None))
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(profile, executable_path="/usr/bin/chromium", headless=True,
                                                   args=ARGS, viewport={"width": 1120, "height": 1000})
        page = ctx.new_page()
        page.goto(server.url)
        page.wait_for_function("window.studio && window.studio.settled && window.studio.settled()")
        box = page.locator("#canvas").bounding_box()
        page.mouse.move(box["x"] + 255, box["y"] + 300)  # a probe reading under the picture
        page.wait_for_function("window.studio.probeValues !== undefined")
        page.wait_for_timeout(200)
        out = Path(__file__).with_name("shapestudio.png")
        page.screenshot(path=str(out), full_page=True)
        ctx.close()
    server.shutdown()
    print(out)


if __name__ == "__main__":
    main()
