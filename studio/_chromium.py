"""Where Chromium is, for the studio's browser tests, its benchmark and its screenshot script.

``$SHAPEMAPS_CHROMIUM`` if set, else the first Chromium on ``PATH``; Playwright
drives it headless with :data:`ARGS`.
"""

import os
import shutil

#: Command-line switches of a quiet headless Chromium (no GPU, no network chatter, no first-run pages).
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: Names Chromium goes by on PATH, in the order tried.
NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def chromium_path():
    """Chromium's executable: $SHAPEMAPS_CHROMIUM, else the first of :data:`NAMES` on PATH, else None."""
    env = os.environ.get("SHAPEMAPS_CHROMIUM")
    if env:
        return env
    for name in NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None
