"""Render the README's gallery from the shipped samples, by running its commands.

    python samples/make_gallery.py          # updates docs/gallery/*.png
    python samples/make_gallery.py --gif    # also remakes docs/gallery/bottle_circling.gif

Every picture is made by the exact ``shapecomp`` command(s) the README prints
under it (:data:`GALLERY`), run in-process; ``tests/test_gallery.py`` runs them
again and compares with the tracked files, and checks that the README prints
each command. A file is rewritten only where the new render differs from it by
more than 1/255 (the last bit of a remap can differ between machines), so
regenerating on another machine leaves the repository alone.
"""

import shlex
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "gallery"

#: name -> (the commands, as typed from the repository's root, each writing out/NAME.png;
#: how to assemble their outputs; the README's caption). "pass:NAME" takes that render pass
#: from --passes out/NAME_passes instead of the composite; "strip:r0,r1,c0,c1" crops each
#: command's output and sets them side by side.
_LIT = ("shapecomp samples/bottle/shape.png --dark samples/bottle/dark.png --bright samples/bottle/bright.png "
        "--w 1 --specular --env-follows-light")
GALLERY = {
    "bottle": ([f"{_LIT} --light point:200,110,0.4 -o out/bottle.png"], None,
               "the README's first command: the shipped bottle painted dark and bright "
               "(samples/make_shading.py), lit by a point light at its upper left, over the shipped "
               "photograph, reflecting the shipped studio environment, which follows the light"),
    "bottle_label": (["shapecomp samples/bottle/shape.png -f samples/bottle/foreground.png -o out/bottle_label.png"],
                     None, "with a painted foreground (the label) over the glass"),
    "bottle_frosted": (["shapecomp samples/bottle/shape.png --gloss 6 --translucency 3 -o out/bottle_frosted.png"],
                       None, "frosted: gloss and translucency"),
    "bottle_fresnel": (["shapecomp samples/bottle/shape.png --passes out/bottle_fresnel_passes "
                        "-o out/bottle_fresnel.png"], "pass:fresnel",
                       "the Fresnel weight f alone (the `fresnel` render pass)"),
    "impossible": (["shapecomp samples/impossible/shape.png -b samples/backgrounds/chelsea.png --at 97,22 "
                    "--gloss 2 --scale 0.35 -o out/impossible.png"], None,
                   "an impossible object, a rotating field no height field has"),
    "sphere_a": ([f"shapecomp samples/sphere/shape.png -b samples/backgrounds/astronaut.png --no-reflection "
                  f"--scale 0.5 --at 128,128 --a {a} -o out/ball_{a}.png" for a in ("-0.6", "0.3", "1.0")],
                 "strip:96,416,96,416",
                 "a glass ball with `--a -0.6` (shrinks), `0.3` (magnifies), `1.0` (inverts), cropped"),
    "shower_door": (["shapecomp samples/tile/shape.png -b samples/backgrounds/astronaut.png --tile "
                     "--no-reflection --a 0.8 -o out/shower_door.png"], None, 'a painterly "shower door"'),
    "wine": (["shapecomp samples/meshes/wine_bottle_shape.png --tint 0.55,0.05,0.1 --density 3 --scale 0.6 "
              "--at 200,0 -o out/wine.png"], None,
             "tinted glass: the mesh wine bottle, red where it is thick (Beer–Lambert)"),
    "bottle_lights": ([f"{_LIT} --light point:{p} -o out/bottle_{n}.png"
                       for n, p in (("left", "130,230,0.35"), ("top", "320,20,0.35"), ("right", "510,230,0.35"))],
                      "strip:15,420,200,440",
                      "painted shading (docs/shading.md): the same painted bottle under a light at its left, "
                      "above it and at its right, cropped"),
    "blend_modes": ([f"shapecomp samples/bottle/shape.png -f samples/bottle/foreground.png --blend {m} "
                     f"-o out/blend_{m}.png" for m in ("normal", "multiply", "screen", "difference")],
                    "strip:15,420,200,440",
                    "blend modes (docs/blend.md): the same glass and label over the same photograph, "
                    "`--blend` normal, multiply, screen and difference, cropped"),
    "environment_illumination": ([
        "shapecomp samples/bottle/shape.png -b samples/bottle/bright.png --a 0 --no-reflection -o out/painting.png",
        "shapecomp samples/bottle/shape.png -b samples/bottle/bright.png --a 0 --mirror --gloss 12 "
        "--reflection-blend multiply -o out/lit_by_studio.png",
        "shapecomp samples/bottle/shape.png -b samples/bottle/bright.png -e samples/backgrounds/astronaut.png "
        "--a 0 --mirror --gloss 20 --reflection-blend multiply -o out/lit_by_photo.png"],
        "strip:15,420,200,440",
        "environment illumination, as the paper suggests (a glossy reflection combined by multiplication; "
        "docs/blend.md): the bright painting as the background, alone, then multiplied by the blurred "
        "studio environment and by a blurred photograph seen along the shape map's normal (`--mirror`: "
        "f = 1; `--a 0`: no refraction), cropped"),
}


#: The light-circling animation (docs/gallery/bottle_circling.gif): this command, cropped
#: to the bottle (rows, columns) and written at half size.
CIRCLING = (f"{_LIT} --light point:130,230,0.35 --sweep light_angle=0:330:12 --fps 6 -o out/bottle_circling.gif",
            (15, 420, 200, 440))


def circling_gif(path):
    """Run :data:`CIRCLING` and write its frames, cropped and halved, as a looping GIF at `path`."""
    import cv2
    import imageio.v2 as imageio

    from shapemaps.tools.shapecomp import main as shapecomp

    command, (r0, r1, c0, c1) = CIRCLING
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "out").mkdir()
        argv = [str(ROOT / a) if a.startswith("samples/") else str(Path(tmp) / a) if a.startswith("out/") else a
                for a in shlex.split(command)[1:]]
        if shapecomp(argv + ["-q"]) != 0:
            raise RuntimeError(f"gallery command failed: {command}")
        frames = imageio.mimread(argv[argv.index("-o") + 1])
    small = [cv2.resize(np.ascontiguousarray(f[r0:r1, c0:c1, :3]), ((c1 - c0) // 2, (r1 - r0) // 2),
                        interpolation=cv2.INTER_AREA) for f in frames]
    imageio.mimsave(path, small, duration=1000 / 6, loop=0)


def _strip(images, gap=4):
    h = max(im.shape[0] for im in images)
    parts = []
    for im in images:
        pad = np.ones((h - im.shape[0],) + im.shape[1:], np.float32)
        parts += [np.vstack([im, pad]), np.ones((h, gap, 3), np.float32)]
    return np.hstack(parts[:-1])


def render_entry(name):
    """Run one gallery entry's commands in a scratch folder; return its picture, float32 (H, W, 3)."""
    import shapemaps.render as render
    from shapemaps.tools.shapecomp import main as shapecomp

    commands, assemble, _ = GALLERY[name]
    images = []
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "out").mkdir()
        for command in commands:
            argv = shlex.split(command)[1:]
            argv = [str(ROOT / a) if a.startswith("samples/") else
                    str(Path(tmp) / a) if a.startswith("out/") else a for a in argv]
            if shapecomp(argv + ["-q"]) != 0:
                raise RuntimeError(f"gallery command failed: {command}")
            output = Path(argv[argv.index("-o") + 1])
            if assemble and assemble.startswith("pass:"):
                passes = Path(argv[argv.index("--passes") + 1])
                output = passes / f"{assemble[5:]}.png"
            images.append(render.read_image(output))
    if assemble and assemble.startswith("strip:"):
        r0, r1, c0, c1 = map(int, assemble[6:].split(","))
        return _strip([im[r0:r1, c0:c1] for im in images])
    image = images[0]
    return np.repeat(image[..., None], 3, -1) if image.ndim == 2 else image[..., :3]


def readme_table():
    """The README's gallery table (markdown), two pictures a row, each with its commands."""
    rows = ["| | |", "|---|---|"]
    names = list(GALLERY)
    for k in range(0, len(names), 2):
        pair = names[k:k + 2]
        rows.append("| " + " | ".join(f"![{n}](docs/gallery/{n}.png)" for n in pair) + " |")
        rows.append("| " + " | ".join(GALLERY[n][2] + ": " + "<br>".join(f"`{c}`" for c in GALLERY[n][0])
                                      for n in pair) + " |")
    return "\n".join(rows)


def main():
    import shapemaps.render as render

    OUT.mkdir(parents=True, exist_ok=True)
    for name in GALLERY:
        image = render_entry(name)
        path = OUT / f"{name}.png"
        if path.is_file():
            old = render.read_image(path)
            if old.shape == image.shape and np.abs(old - image).max() <= 1 / 255 + 1e-6:
                print(f"{path}: unchanged")
                continue
        render.write_image(path, image, bits=8)
        print(f"{path}: written")
    gif = OUT / "bottle_circling.gif"
    if not gif.is_file() or "--gif" in sys.argv:
        circling_gif(gif)
        print(f"{gif}: written")
    if "--table" in sys.argv:
        print(readme_table())


if __name__ == "__main__":
    main()
