"""Make docs/images/snell_twosided.png: a glass rabbit over the shipped photograph, three ways.

    python docs/images/snell_twosided.py

The rabbit is ``shapemaps.authoring.mesh._shapes.rabbit()`` (blended ellipsoids,
49k faces), mapped by ``mesh_to_shapemap(..., two_sided=True)`` at 320² (2x2
samples). Columns: the symmetric Snell mode (no back map; --object-depth set to
the mesh's true thickness unit), the two-sided Snell mode (with the back map),
and a ray trace of the mesh itself (tests/reference_refraction.py: Embree,
Snell and total internal reflection at every hit). Rows: the background plane
D = 1 and D = 3 layer shorter sides behind the layer plane; η = 1.5, no
reflection (trapped rays are black), no blur. The background is
render/data/background.png (scikit-image `rocket`, public domain). Prints the
endpoint errors against the trace over the two-crossing pixels.
"""

import sys
import warnings
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

import shapemaps.render as render  # noqa: E402
from shapemaps.authoring.mesh import _shapes, mesh_to_shapemap  # noqa: E402
from shapemaps.render._sample import sample  # noqa: E402
from shapemaps.render._snell import snell_lookup  # noqa: E402
from reference_refraction import trace  # noqa: E402

N, ETA = 320, 1.5


def label(image, text):
    out = np.ascontiguousarray(np.rint(np.clip(image, 0, 1) * 255).astype(np.uint8))
    (w, h), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.55, 1)
    out[4:h + 14, 4:w + 14] //= 3
    cv2.putText(out, text, (9, h + 8), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return out.astype(np.float32) / 255


def main():
    mesh = _shapes.rabbit()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sm, back, rep = mesh_to_shapemap(mesh, size=N, two_sided=True, return_report=True)
    bg = render.default_background()
    H, W = bg.shape[:2]
    at = ((W - N) // 2, (H - N) // 2 + 40)
    win = (slice(at[1], at[1] + N), slice(at[0], at[0] + N))
    clear = dict(optics="snell", ior=ETA, no_reflection=True, adaptive_blur=0, w=1.0, at=at)
    x0, x1, y0, y1 = rep.window
    pix = (x1 - x0) / N
    plane = 0.5 * (mesh.vertices[:, 2].min() + mesh.vertices[:, 2].max())
    jj, ii = np.meshgrid(np.arange(N), np.arange(N))
    cov = (sm.c > 0) & (back.c > 0)
    xs, ys = x0 + (jj[cov] + 0.5) * pix, y1 - (ii[cov] + 0.5) * pix
    rows = []
    for D in (1.0, 3.0):
        sym = render.composite(sm, bg, object_depth=rep.object_depth, bg_distance=D, **clear)[win]
        two = render.composite(sm, bg, back_map=back, bg_distance=D, **clear)[win]
        end, crossings, tir, _ = trace(mesh, xs, ys, ior=ETA, plane_z=plane - D * (x1 - x0))
        col = np.full((N, N), np.nan, np.float32)
        row = np.full((N, N), np.nan, np.float32)
        col[cov], row[cov] = (end[:, 0] - x0) / pix - 0.5, (y1 - end[:, 1]) / pix - 0.5
        ok = np.isfinite(col)
        seen = sample(bg, np.where(ok, col + at[0], 0).astype(np.float32), np.where(ok, row + at[1], 0).astype(np.float32))
        seen[~ok] = 0  # trapped (total internal reflection): black, as the renderer shows it without reflection
        c = np.where(cov, sm.c, 0)[..., None]
        traced = c * seen + (1 - c) * bg[win]
        rows.append(np.hstack([label(sym, f"symmetric, D = {D:g}"), label(two, f"two-sided, D = {D:g}"),
                               label(traced, "ray trace of the mesh")]))
        for name, kw in (("two-sided", dict(back_map=back)), ("symmetric", dict(object_depth=rep.object_depth))):
            lc, lr, _, t = snell_lookup(sm.x, sm.y, sm.d, sm.c, ior=ETA, bg_distance=D, w=1, **kw)
            good = cov & ok & ~t & ~back.multi
            good[cov] &= crossings == 2
            e = np.hypot(lc - col, lr - row)[good]
            print(f"D = {D:g}, {name:9s}: median {np.median(e):7.3f} px, p90 {np.percentile(e, 90):7.3f} px "
                  f"over {good.sum()} two-crossing pixels")
    print(f"{rep.multi_crossing_pixels} pixels cross the surface more than twice (the ears over the head)")
    render.write_image(Path(__file__).with_suffix(".png"), np.vstack(rows))


if __name__ == "__main__":
    main()
