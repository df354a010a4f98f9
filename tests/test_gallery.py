"""The README's gallery reproduces: each picture is what its printed command writes."""

import sys
from pathlib import Path

import numpy as np
import pytest

import shapemaps.render as render

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "samples"))
import make_gallery  # noqa: E402

README = (ROOT / "README.md").read_text()


@pytest.mark.parametrize("name", list(make_gallery.GALLERY))
def test_gallery_picture_is_what_its_command_writes(name):
    tracked = render.read_image(ROOT / "docs" / "gallery" / f"{name}.png")
    again = make_gallery.render_entry(name)
    assert again.shape == tracked.shape
    # 8-bit files; the last bit of a remap may differ between machines (measured: 0 here)
    assert np.abs(again - tracked).max() <= 1 / 255 + 1e-6


def test_readme_prints_every_gallery_command():
    assert make_gallery.readme_table() in README


def test_readme_first_command_makes_the_first_picture():
    first_block = README.split("```bash\n", 1)[1].split("```", 1)[0]
    command = make_gallery.GALLERY["bottle"][0][0]
    assert first_block.strip().endswith(command), (first_block, command)
