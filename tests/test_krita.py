"""Against the real Krita (Debian's 5.1.5), headless under Xvfb: our files open in it, its files read here.

One module fixture runs every Krita job in one ``xvfb-run`` with one fresh HOME (Krita's first start
takes ~9 s, later ones ~1 s): ``krita --export`` of our 8- and 16-bit result.ora and result.psd, and
``kritarunner`` building a layered painting (cropped on save by Krita itself, a group, hidden layers,
names in any case) from known layers and saving it as .ora and .psd from an 8- and a 16-bit document.
A job that does not finish in its time limit is a dialog Krita waits on (a headless run cannot answer it).
"""

import fcntl
import json
import os
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

import shapemaps.render as render
from shapemaps.tools import paintfiles
from shapemaps.tools.shapecomp import main as shapecomp
from test_blend import modes_expected, modes_painting
from test_paintfiles import H, W, krita_painting, lens, separate_files

pytestmark = pytest.mark.krita
SCRIPTS = Path(__file__).parent / "krita"
OURS = ("r8.ora", "r16.ora", "r8.psd", "r16.psd")
MODES = "modes.ora"  # one band per blend mode (test_blend.modes_painting)
KRITAS = ("k8.ora", "k8.psd", "k16.ora", "k16.psd")


def _our_files(d):
    rng = np.random.default_rng(5)
    bg = rng.random((H, W, 3)).astype(np.float32)
    render.write_image(d / "bg8.png", bg)
    render.write_image(d / "bg16.png", bg, bits=16)
    render.write_image(d / "env.png", rng.random((20, 30, 3)).astype(np.float32))
    render.write_shapemap(d / "shape.png", lens())
    v = np.mgrid[0:24, 0:32][0].astype(np.float32)
    render.write_image(d / "fg.png", np.dstack([rng.random((24, 32, 3)), np.clip((v - 8) / 10, 0, 1)]), bits=16)
    for bits in (8, 16):
        args = [str(d / "shape.png"), "-b", str(d / f"bg{bits}.png"), "-e", str(d / "env.png"), "-f",
                str(d / "fg.png"), "--at", "20,10", "--gloss", "1.5", "--alpha-g", "0.8", "-q"]
        for out in (f"c{bits}.png", f"r{bits}.ora", f"r{bits}.psd"):
            assert shapecomp([*args, "-o", str(d / out)]) == 0
    modes_painting(d / MODES)


def _spec(d, bits):
    layers = []
    for i, (name, codes, x, y, opacity, visible, group) in enumerate(krita_painting(bits)):
        raw = d / f"layer{bits}_{i}.raw"
        raw.write_bytes(np.ascontiguousarray(codes[..., [2, 1, 0, 3]]).astype(f"<u{bits // 8}").tobytes())
        layers.append(dict(name=name, raw=str(raw), x=x, y=y, w=codes.shape[1], h=codes.shape[0],
                           opacity=round(opacity * 255), visible=visible, group=group[0] if group else None))
    spec = d / f"spec{bits}.json"
    spec.write_text(json.dumps(dict(size=[W, H], depth=f"U{bits}", layers=layers,
                                    outputs=[str(d / f"k{bits}.ora"), str(d / f"k{bits}.psd")])))
    return spec


@pytest.fixture(scope="module")
def krita(tmp_path_factory):
    """Run all Krita jobs once per test session, whichever xdist worker comes first (the others wait on a
    lock and reuse its results); returns the folder (exports as <name>.png, exit codes as <job>.rc)."""
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    d = shared / "krita-jobs"
    with open(shared / "krita-jobs.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (d / "done").exists():
            _run_jobs(d)
            (d / "done").touch()
    return d


def _run_jobs(d):
    d.mkdir(exist_ok=True)
    (d / "home").mkdir(exist_ok=True)
    _our_files(d)
    (d / "home").chmod(0o700)
    # job NAME LIMIT COMMAND...: COMMAND under its own xvfb-run, its output in NAME.log, its exit status in
    # NAME.rc (124: LIMIT seconds passed, i.e. a dialog). The first start builds Krita's resource database in
    # the fresh HOME (9 s when quiet, minutes on a loaded machine): it gets the long limit. Other developers'
    # test runs start Xvfb servers too: a job whose display went away or never came (Qt's xcb plugin fails,
    # exit 134) is tried again on another server.
    lines = ["set -u",
             "lost() { [ $rc = 134 ] || { [ $rc != 0 ] && grep -qs 'could not connect to display\\|Xvfb failed' $1; }; }",
             "job() { name=$1; limit=$2; shift 2; for try in 1 2 3 4 5; do"
             " timeout $limit xvfb-run -a -n $((100 + RANDOM % 800)) \"$@\" > $name.log 2>&1; rc=$?;"
             " lost $name.log || break; sleep $((try * 3)); done; echo $rc > $name.rc; }"]
    for bits in (8, 16):
        lines.append(f"job build{bits} {600 if bits == 8 else 240} kritarunner -s build_painting -f main "
                     f"{_spec(d, bits)}")
    for name in (*OURS, MODES):
        lines.append(f"job {name} 240 krita --export --export-filename {name}.png {name}")
    lines.append("job convert16 240 kritarunner -s export16 -f main r16.ora r16.ora.u16.png")
    (d / "jobs.sh").write_text("\n".join(lines) + "\n")
    # kritarunner's Python is Debian's: PyQt5 comes from python3-pyqt5, whatever venv runs the tests
    env = dict(os.environ, HOME=str(d / "home"), XDG_RUNTIME_DIR=str(d / "home"),
               PYTHONPATH=os.pathsep.join([str(SCRIPTS), "/usr/lib/python3/dist-packages"]))
    subprocess.run(["bash", "jobs.sh"], cwd=d, env=env,
                   timeout=2400, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _rc(d, job):
    rc = (d / f"{job}.rc").read_text().strip() if (d / f"{job}.rc").exists() else "missing"
    assert rc == "0", f"{job}: exit {rc} ({'timed out: a dialog?' if rc == '124' else 'failed'}); log: " + (
        (d / f"{job}.log").read_text()[-800:] if (d / f"{job}.log").exists() else "none")


@pytest.mark.parametrize("name", OURS)
def test_our_result_files_open_in_krita_and_export_the_composite(krita, name):
    """No dialog (the job ends in its time limit) and the composite, exactly at 8 bits."""
    _rc(krita, name)
    bits = 16 if name.startswith("r16") else 8
    exported, want = render.read_image(krita / f"{name}.png"), render.read_image(krita / f"c{bits}.png")
    assert exported.shape[:2] == want.shape[:2]
    if exported.shape[2] == 4:
        assert exported[..., 3].min() == 1
    err = np.abs(exported[..., :3] - want).max()
    codes = np.rint(exported[..., :3] * 255) - np.rint(want * 255)
    print(f"{name}: Krita exports {render.image_bits(krita / f'{name}.png')} bits, off by {err * 255:.3f} "
          f"8-bit levels ({err * 65535:.1f} 16-bit levels); {np.count_nonzero(codes)} of {codes.size} codes "
          "unlike our composite rounded to 8 bits")
    if name == "r16.ora":
        # Krita opens an .ora into an 8-bit document (its layers stay 16-bit) and converts from the embedded
        # sRGB to its own (sRGB-elle-V2-srgbtrc): measured 0.529 levels, 33 of 9216 codes one off rounding
        assert render.image_bits(krita / f"{name}.png") == 8 and err <= 0.55 / 255 and np.abs(codes).max() <= 1
    else:  # measured: r8.ora, r8.psd 0; r16.psd 0.0 16-bit levels (a 16-bit export)
        assert err <= (0 if bits == 8 else 0.5 / 65535)


def test_krita_blends_our_composite_ops_as_we_do(krita):
    """Each blend mode's composite-op as we write it (svg:multiply, svg:plus, svg:soft-light, ...) flattens in
    Krita to render.blend of the same 8-bit layers: the mapping of docs/blend.md and the W3C formulas agree."""
    _rc(krita, MODES)
    exported = render.read_image(krita / f"{MODES}.png")[..., :3]
    want = modes_expected(krita / MODES, 8)
    err = np.abs(exported - want).reshape(len(render.BLEND_MODES), -1).max(axis=1)
    print("Krita's flattening against render.blend, 8-bit levels: "
          + ", ".join(f"{m} {e * 255:.2f}" for m, e in zip(render.BLEND_MODES, err)))
    assert err.max() <= 1 / 255  # measured 2026-12-15: 0.45 (add) to 0.87 (multiply): 8-bit rounding


def test_our_16_bit_ora_keeps_16_bits_in_a_16_bit_krita_document(krita):
    """Converted to 16 bits in Krita, the 16-bit .ora's picture is ours within 0.5 8-bit levels."""
    _rc(krita, "convert16")
    exported = krita / "r16.ora.u16.png"
    assert render.image_bits(exported) == 16
    err = np.abs(render.read_image(exported)[..., :3] - render.read_image(krita / "c16.png")).max()
    print(f"r16.ora in a 16-bit Krita document: off by {err * 255:.3f} 8-bit levels ({err * 65535:.1f} 16-bit)")
    assert err <= 0.5 / 255  # measured: see the report


@pytest.mark.parametrize("name", KRITAS)
def test_a_painting_krita_saved_composites_as_its_layers_given_as_separate_files(krita, name, tmp_path):
    bits = 16 if name.startswith("k16") else 8
    _rc(krita, f"build{bits}")
    painting = paintfiles.read_painting(krita / name)
    assert painting.size == (W, H)
    shape = painting.role("shape")
    assert shape.image.shape[:2] != (24, 32) and not shape.visible  # Krita cropped it; it is hidden
    assert "Glass" in shape.groups and painting.role("foreground").opacity == pytest.approx(0.6)
    flags = ["--gloss", "1.5", "-q"]
    assert shapecomp([str(krita / name), "-o", str(tmp_path / "out.png"), *flags]) == 0
    assert shapecomp([*separate_files(tmp_path, krita_painting(bits), bits), "-o", str(tmp_path / "want.png"),
                      *flags]) == 0
    if name == "k16.ora":  # Krita's .ora export writes 8-bit layers even from a 16-bit document
        with zipfile.ZipFile(krita / name) as zf:
            depths = {zf.read(n)[24] for n in zf.namelist() if n.startswith("data/")}
        assert depths == {8} and painting.bits == 8
        ours = {n.lower(): c for n, c, *_ in krita_painting(16)}
        err = max(np.abs(painting.on_canvas(painting.role(role)) / 255 - paintfiles._place(
            paintfiles.Layer(role, ours[role], x, y), (W, H)) / 65535).max()
            for role, x, y in (("shape", 20, 10), ("background", 0, 0)))
        print(f"k16.ora: Krita wrote the 16-bit layers at 8 bits, off by {err * 255:.2f} levels")  # measured 0.50
        assert err <= 0.5 / 255 + 1e-6
        return
    assert render.image_bits(tmp_path / "out.png") == bits
    assert (tmp_path / "out.png").read_bytes() == (tmp_path / "want.png").read_bytes()
