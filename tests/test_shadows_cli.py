"""shapecomp's shadow flags (issue 13): checked in the user's words before anything is written."""

from pathlib import Path

import pytest

from shapemaps.tools.shapecomp import main

SPHERE = Path(__file__).resolve().parents[1] / "samples" / "sphere" / "shape.png"


@pytest.mark.parametrize("flags, word", [(["--ao", "2"], "--ao"), (["--bg-shadow", "-0.1"], "--bg-shadow"),
                                         (["--light-radius", "nan"], "--light-radius"),
                                         (["--ao-radius", "1e9"], "--ao-radius")])
def test_bad_shadow_flags_are_one_line(tmp_path, capsys, flags, word):
    out = tmp_path / "o.png"
    assert main([str(SPHERE), "-o", str(out), *flags]) == 2
    err = capsys.readouterr().err
    assert word in err and err.count("\n") == 1
    assert not out.exists()


def test_shadow_flags_render(tmp_path):
    out = tmp_path / "o.png"
    assert main([str(SPHERE), "-o", str(out), "--shadows", "--ao", "0.5", "--bg-shadow", "0.4",
                 "--shadow-height", "field", "-q"]) == 0
    assert out.is_file()


def test_light_shadows_and_passes(tmp_path):
    out = tmp_path / "o.png"
    assert main([str(SPHERE), "-o", str(out), "--light", "dir:1,0.5,0.6", "--shadows", "--light-radius", "0.05",
                 "--ao", "0.5", "--bg-shadow", "0.4", "--object-depth", "0.5", "--passes", str(tmp_path / "p"),
                 "-q"]) == 0
    assert (tmp_path / "p" / "shadow.png").is_file() and (tmp_path / "p" / "ao.png").is_file()
