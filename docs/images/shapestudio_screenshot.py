"""Regenerate docs/images/shapestudio.png: the page with the shipped samples, in Chromium.

Chromium is found as the tests find it: ``$SHAPEMAPS_CHROMIUM``, else the
first ``chromium`` (or ``chromium-browser``, ``google-chrome``) on PATH.

The bottle is shown with painted shading (docs/format.md §8), a point light
(its ring on the picture) and a dim cool directional light (its square): its
dark and bright paintings are samples/bottle/dark.png and bright.png
(samples/make_shading.py) with regions.png as the alpha control when they
exist, else made here from the label painting (a dim and a brightened copy).

    python docs/images/shapestudio_screenshot.py
"""

import tempfile
from pathlib import Path

import numpy as np
from playwright.sync_api import sync_playwright

import shapemaps.render as render
import shapemaps.studio as studio
from shapemaps.studio._chromium import ARGS, chromium_path

BOTTLE = Path(__file__).resolve().parents[2] / "samples" / "bottle"


def paintings(folder):
    """Paths of the bottle's dark and bright paintings."""
    if (BOTTLE / "dark.png").is_file() and (BOTTLE / "bright.png").is_file():
        return BOTTLE / "dark.png", BOTTLE / "bright.png"
    fg = render.read_image(BOTTLE / "foreground.png")
    rgb, alpha = fg[..., :3], fg[..., 3:]
    render.write_image(folder / "dark.png", np.dstack([rgb * 0.25, alpha]))
    render.write_image(folder / "bright.png", np.dstack([np.clip(rgb * 1.2 + 0.15, 0, 1), alpha]))
    return folder / "dark.png", folder / "bright.png"


def main():
    chromium = chromium_path()
    if chromium is None:
        raise SystemExit("no Chromium: install it (sudo apt-get install chromium) or set SHAPEMAPS_CHROMIUM")
    with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory() as profile:
        dark, bright = paintings(Path(tmp))
        regions = BOTTLE / "regions.png" if (BOTTLE / "regions.png").is_file() else None
        st = studio.studio_from_files(BOTTLE / "shape.png", dark=dark, bright=bright, alpha_control=regions,
                                      lights=["point:170,120,0.6:colour=1,0.92,0.8",
                                              "dir:-0.6,0.3,0.75:colour=0.6,0.7,1:intensity=0.3"])
        if regions is not None:  # the shell see-through, the label and the liquid nearly opaque
            st.params = render.resolve_params({**st.params, "alpha_rgb": (0.35, 1.0, 0.85)})
        server = studio.serve_in_thread(st)
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(profile, executable_path=chromium, headless=True,
                                                       args=ARGS, viewport={"width": 1120, "height": 1000})
            page = ctx.new_page()
            page.goto(server.url)
            page.wait_for_function("window.studio && window.studio.settled && window.studio.settled()")
            box = page.locator("#canvas").bounding_box()
            page.mouse.move(box["x"] + 300, box["y"] + 300)  # a probe reading under the picture
            page.wait_for_function("window.studio.probeValues !== undefined")
            page.wait_for_timeout(200)
            out = Path(__file__).with_name("shapestudio.png")
            page.screenshot(path=str(out), full_page=True)
            ctx.close()
        server.shutdown()
    print(out)


if __name__ == "__main__":
    main()
