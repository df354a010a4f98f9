"""Photographs for the photo2shapemap tests, rendered by pyrender (offscreen, EGL).

The scene is what the issue describes: Lambertian objects lit by a red source
filling the half-space x > 0 and a green one filling y > 0, each made of many
directional lights (a spherical Fibonacci set, equal solid angle per light),
in front of a real photograph (scikit-image's bundled samples) or a flat
backdrop, seen by an orthographic camera along -z and saved sRGB-encoded as a
camera would, with a little sensor noise.

For a uniform half-space source the irradiance is pi (1 + n.L) / 2, so the
linear red channel is ``k rho (1 + n_x) / 2`` (k the exposure, rho the albedo).

pyrender's metallic-roughness shader is used with three edits, made to a copy
of its shader folder at run time (each asserted to apply): the dielectric
specular F0 (0.04) is set to 0 and n.l is clamped at 0 instead of 0.001, so
the BRDF is exactly Lambertian as the issue asks, and its output curve
``pow(c, 1/2.2)`` is replaced by the exact sRGB curve, so the 8-bit frame
buffer holds what a camera's sRGB JPEG or PNG would.

The truth (silhouette at pixel centres and the shading normal, i.e. vertex
normals interpolated barycentrically as pyrender's smooth shading does) comes
from an independent ray cast with trimesh, not from the renderer.
"""

import atexit
import functools
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

_SRGB_OUT = """
    vec3 lin = clamp(color.xyz, 0.0, 1.0);
    vec3 hi = 1.055 * pow(lin, vec3(1.0 / 2.4)) - 0.055;
    vec3 enc = mix(lin * 12.92, hi, step(vec3(0.0031308), lin));
    frag_color = clamp(vec4(enc, color.a * base_color.a), 0.0, 1.0);"""

_EDITS = [
    ("    frag_color = clamp(vec4(pow(color.xyz, vec3(1.0/2.2)), color.a * base_color.a), 0.0, 1.0);",
     _SRGB_OUT),
    ("vec3 dialectric_spec = vec3(min_roughness);", "vec3 dialectric_spec = vec3(0.0);"),
    ("float nl = clamp(dot(n, l), 0.001, 1.0);", "float nl = clamp(dot(n, l), 0.0, 1.0);"),
]


def _pyrender():
    """Import pyrender offscreen (EGL); NumPy 2 dropped ``np.infty``, which it uses."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    if not hasattr(np, "infty"):
        np.infty = np.inf
    import pyrender
    import pyrender.renderer

    # 4 lights of each type is pyrender's default cap; the shader takes more.
    pyrender.renderer.MAX_N_LIGHTS = 160
    return pyrender


@functools.lru_cache(maxsize=1)
def _shader_dir():
    pyrender = _pyrender()
    src = Path(pyrender.__file__).parent / "shaders"
    dst = Path(tempfile.mkdtemp(prefix="shapemaps-shaders-"))
    atexit.register(shutil.rmtree, dst, ignore_errors=True)
    shutil.copytree(src, dst, dirs_exist_ok=True)
    text = (dst / "mesh.frag").read_text()
    for old, new in _EDITS:
        assert text.count(old) == 1, f"pyrender's mesh.frag changed: {old!r}"
        text = text.replace(old, new)
    (dst / "mesh.frag").write_text(text)
    return str(dst)


def half_space_directions(axis, n):
    """About `n` unit vectors, equal solid angle each, filling {l : l . axis > 0}."""
    k = np.arange(2 * n) + 0.5
    z = 1 - 2 * k / (2 * n)
    phi = np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z * z)
    pts = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return pts[pts @ np.asarray(axis, float) > 0]


def _light_pose(direction):
    """Pose whose +z points at the light (pyrender lights shine along -z)."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, y, z], axis=1)
    return pose


def blob(*, subdivisions=4, seed=3, amount=0.22):
    """An irregular, smooth, star-shaped mesh: an icosphere with a random bumpy radius."""
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    rng = np.random.default_rng(seed)
    v = mesh.vertices
    radius = np.ones(len(v))
    for _ in range(6):
        freq = rng.normal(size=3) * 1.8
        radius += amount / 3 * np.sin(v @ freq + rng.uniform(0, 2 * np.pi))
    return trimesh.Trimesh(v * radius[:, None], mesh.faces, process=False)


def sphere(*, subdivisions=5):
    import trimesh

    return trimesh.creation.icosphere(subdivisions=subdivisions)


def placed(mesh, *, scale=1.0, offset=(0.0, 0.0), rotate=0.0):
    """A copy of `mesh` scaled, rotated about the view axis, then moved in x, y."""
    import trimesh

    out = mesh.copy()
    m = trimesh.transformations.rotation_matrix(rotate, [0.3, 1, 0.2])
    m[:3, :3] *= scale
    m[:2, 3] = offset
    out.apply_transform(m)
    return out


BACKGROUNDS = ("astronaut", "coffee", "chelsea", "rocket")


# Warm backdrops (issue 20): procedural, seeded; the warm material lies beside
# and under the objects as a table, a pot or a cloth would, and reaches the
# frame's border only in part, so GrabCut's border seed sees little of it.
WARM_BACKDROPS = ("wood", "terracotta", "red cloth")


def _noise(shape, rng, sigma):
    """Gaussian noise smoothed over `sigma` px, rescaled to unit standard deviation."""
    import cv2

    n = cv2.GaussianBlur(rng.normal(size=shape).astype(np.float32), (0, 0), sigma)
    return n / max(float(n.std()), 1e-9)


def _wall(shape, rng):
    """A pale grey plaster wall, a little brighter at the top (float sRGB in [0, 1])."""
    h, w = shape
    ramp = np.linspace(0.78, 0.68, h)[:, None] + 0.015 * _noise(shape, rng, 2)
    return np.dstack([ramp * 0.97, ramp * 0.98, ramp]).astype(np.float32)


def warm_backdrop(name, shape, *, seed=0):
    """A procedural warm backdrop from WARM_BACKDROPS, `shape` (H, W), uint8 sRGB.

    - 'wood': a dark, reddish wooden table top over the lower third of the
      frame (the objects stand on it, overlapping it): wavy grain, fine fibres.
    - 'terracotta': a terracotta saucer under the sphere, as the coffee cup's
      saucer lies under it (an ellipse shaded towards its rim, speckled), on the
      plaster wall; it does not reach the frame's border.
    - 'red cloth': a deep red cloth under both objects, up to a wavy line at
      55 % of the height and over the bottom border's middle only, with smooth
      folds and a woven texture.
    """
    rng = np.random.default_rng(seed)
    h, w = shape
    ii, jj = np.mgrid[:h, :w].astype(np.float32)
    u, v = jj / w, ii / h
    out = _wall(shape, rng)
    if name == "wood":
        warp = 0.04 * np.sin(2 * np.pi * (1.3 * u + 0.2)) + 0.015 * _noise(shape, rng, 12)
        grain = 0.5 + 0.5 * np.sin(2 * np.pi * 26 * (v + warp))
        tone = 0.72 + 0.2 * grain + 0.05 * _noise(shape, rng, 0.7)
        wood = np.dstack([0.50 * tone, 0.24 * tone, 0.10 * tone])
        region = v > 0.68 + 0.01 * np.sin(2 * np.pi * u)
        out[region] = wood[region]
    elif name == "terracotta":
        t = np.hypot((u - 0.30) / 0.25, (v - 0.80) / 0.14)
        shade = 0.65 + 0.35 * np.clip(1 - t, 0, 1) ** 0.5 - 0.25 * np.exp(-((t - 0.85) / 0.08) ** 2)
        speckle = 1 + 0.06 * _noise(shape, rng, 0.8) + 0.04 * _noise(shape, rng, 4)
        pot = np.dstack([0.70 * shade * speckle, 0.32 * shade * speckle, 0.16 * shade * speckle])
        region = t < 1
        out[region] = pot[region]
    elif name == "red cloth":
        folds = 0.72 + 0.28 * np.sin(2 * np.pi * (3.2 * u + 0.8 * v + 0.15 * _noise(shape, rng, 10)))
        weave = (1 + 0.05 * np.where((ii.astype(int) + jj.astype(int)) % 2 == 0, 1.0, -1.0)
                 + 0.03 * _noise(shape, rng, 0.6))
        cloth = np.dstack([0.60 * folds * weave, 0.06 * folds * weave, 0.07 * folds * weave])
        region = (v > 0.55 + 0.04 * np.sin(2 * np.pi * (2 * u + 0.3))) & (
            np.abs(u - 0.5) < 0.47 - 0.25 * np.clip(v - 0.75, 0, 1))
        out[region] = cloth[region]
    else:
        raise ValueError(f"unknown warm backdrop {name!r}; one of {WARM_BACKDROPS}")
    return np.clip(np.rint(out * 255), 0, 255).astype(np.uint8)


def background_image(name, shape):
    """A bundled scikit-image photograph (or a WARM_BACKDROPS texture), cropped and
    resized to `shape` (uint8 RGB)."""
    import cv2
    import skimage.data

    if name in WARM_BACKDROPS:
        return warm_backdrop(name, shape)

    img = getattr(skimage.data, name)()
    h, w = shape
    ih, iw = img.shape[:2]
    scale = max(h / ih, w / iw)
    crop_h, crop_w = int(round(h / scale)), int(round(w / scale))
    top, left = (ih - crop_h) // 2, (iw - crop_w) // 2
    img = img[top:top + crop_h, left:left + crop_w]
    return cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)


def render_scene(objects, *, shape=(192, 256), background="astronaut", red_from="right",
                 green_from="top", exposure=0.9, n_lights=64, noise=1.0, seed=0,
                 with_objects=True):
    """Render one photograph.

    Parameters
    ----------
    objects : list of (trimesh.Trimesh, albedo)
        Meshes in world units (the frame spans y in [-1, 1], x in
        [-W/H, W/H]); albedo is a grey value or an (r, g, b) triple in [0, 1].
    background : str or (3,) uint8 or None
        A name from BACKGROUNDS, a flat sRGB colour, or None (black).
    noise : float
        Standard deviation of the Gaussian sensor noise, in 8-bit sRGB codes.
    with_objects : bool
        False renders the clean plate (the same shot without the objects).

    Returns
    -------
    photo : (H, W, 3) uint8, sRGB-encoded.
    """
    pyrender = _pyrender()
    from pyrender.shader_program import ShaderProgramCache

    h, w = shape
    xmag, ymag = w / h, 1.0
    flat = background is None or not isinstance(background, str)
    bg_colour = np.zeros(3) if background is None else (
        np.asarray(background, float) / 255 if flat else np.zeros(3))
    scene = pyrender.Scene(bg_color=[*bg_colour, 1.0], ambient_light=[0.0, 0.0, 0.0])
    if with_objects:
        for mesh, albedo in objects:
            rgb = np.broadcast_to(np.asarray(albedo, float), (3,))
            material = pyrender.MetallicRoughnessMaterial(
                baseColorFactor=[*rgb, 1.0], metallicFactor=0.0, roughnessFactor=1.0)
            scene.add(pyrender.Mesh.from_trimesh(mesh, material=material, smooth=True))
    if not flat:
        scene.add(_backdrop(pyrender, background_image(background, shape), xmag, ymag))
    pose = np.eye(4)
    pose[2, 3] = 10.0
    scene.add(pyrender.OrthographicCamera(xmag=xmag, ymag=ymag, znear=0.1, zfar=30.0), pose=pose)
    red_axis = np.array([1.0 if red_from == "right" else -1.0, 0, 0])
    green_axis = np.array([0, 1.0 if green_from == "top" else -1.0, 0])
    for axis, colour in ((red_axis, [1.0, 0, 0]), (green_axis, [0, 1.0, 0])):
        dirs = half_space_directions(axis, n_lights)
        # Lambert: diffuse = rho / pi * sum_k I n.l_k, and sum_k n.l_k ~ N (1 + n.L) / 4,
        # so I = 2 pi k / N gives k rho (1 + n.L) / 2 (times pyrender's (1 - 0.04)).
        intensity = 2 * np.pi * exposure / len(dirs)
        for d in dirs:
            scene.add(pyrender.DirectionalLight(color=colour, intensity=intensity),
                      pose=_light_pose(d))
    n_lights_used = len(scene.directional_light_nodes)
    assert n_lights_used <= pyrender.renderer.MAX_N_LIGHTS, "pyrender would drop lights"
    renderer = pyrender.OffscreenRenderer(w, h)
    try:
        renderer._renderer._program_cache = ShaderProgramCache(shader_dir=_shader_dir())
        colour, _ = renderer.render(scene)
    finally:
        renderer.delete()
    return sensor_noise(colour[:, :, :3], noise=noise, seed=seed)


def sensor_noise(photo, *, noise=1.0, seed=0):
    """Gaussian noise of `noise` 8-bit codes (seeded) added to a uint8 photo, as
    :func:`render_scene` adds it: ``sensor_noise(render_scene(..., noise=0))`` is
    ``render_scene(...)``."""
    photo = photo.astype(np.float64)
    if noise:
        photo += np.random.default_rng(seed).normal(0.0, noise, photo.shape)
    return np.clip(np.rint(photo), 0, 255).astype(np.uint8)


def _backdrop(pyrender, image, xmag, ymag):
    """A quad filling the frame behind everything, showing `image` unlit (emissive)."""
    z = -5.0
    positions = np.array([[-xmag, -ymag, z], [xmag, -ymag, z], [xmag, ymag, z], [-xmag, ymag, z]],
                         np.float32)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    sampler = pyrender.Sampler(magFilter=9728, minFilter=9728)  # GL_NEAREST: one texel per pixel
    texture = pyrender.Texture(source=np.ascontiguousarray(image), source_channels="RGB",
                               sampler=sampler)
    material = pyrender.MetallicRoughnessMaterial(
        baseColorFactor=[0.0, 0.0, 0.0, 1.0], metallicFactor=0.0, roughnessFactor=1.0,
        emissiveFactor=[1.0, 1.0, 1.0], emissiveTexture=texture)
    prim = pyrender.Primitive(positions=positions, texcoord_0=uv,
                              indices=np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
                              material=material)
    return pyrender.Mesh([prim])


def truth(objects, *, shape=(192, 256)):
    """Silhouette and shading normals at pixel centres, by ray casting with trimesh.

    Returns
    -------
    mask : (H, W) bool
    normals : (H, W, 3) float64, unit, in the axes of docs/format.md §1 (x right, y up, z to the viewer);
        zero outside the mask.
    """
    import trimesh

    h, w = shape
    xmag = w / h
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    px = (2 * (jj + 0.5) / w - 1) * xmag
    py = 1 - 2 * (ii + 0.5) / h
    origins = np.stack([px.ravel(), py.ravel(), np.full(px.size, 10.0)], axis=1)
    dirs = np.tile([0.0, 0.0, -1.0], (len(origins), 1))
    best = np.full(len(origins), -np.inf)
    normals = np.zeros((len(origins), 3))
    for mesh, _ in objects:
        locs, rays, tris = mesh.ray.intersects_location(origins, dirs, multiple_hits=False)
        nearer = locs[:, 2] > best[rays]
        locs, rays, tris = locs[nearer], rays[nearer], tris[nearer]
        bary = trimesh.triangles.points_to_barycentric(mesh.triangles[tris], locs)
        vn = mesh.vertex_normals[mesh.faces[tris]]
        n = np.einsum("ij,ijk->ik", bary, vn)
        normals[rays] = n / np.linalg.norm(n, axis=1, keepdims=True)
        best[rays] = locs[:, 2]
    mask = np.isfinite(best).reshape(h, w)
    return mask, normals.reshape(h, w, 3)


def default_objects():
    """A bright sphere and a darker, bluish irregular blob, side by side."""
    return [
        (placed(sphere(), scale=0.62, offset=(-0.52, 0.05)), 0.85),
        (placed(blob(), scale=0.5, offset=(0.66, -0.1), rotate=0.7), (0.45, 0.35, 0.6)),
    ]


# Camera effects, applied to a noise-free render (``render_scene(..., noise=0)``).
# A phone sensor at ISO 800 has a full well of about 2000 electrons at that
# gain and a read noise of about 3 electrons (SNR ~ 45 at white); the levels
# below scale the electron counts, level 2 being that phone.
NOISE_LEVELS = {1: (8000.0, 1.5), 2: (2000.0, 3.0), 3: (600.0, 5.0)}  # full well e-, read e-
WHITE_BALANCE = (1.04, 1.0, 0.95)  # a slight error: red 4 % high, blue 5 % low


def camera_effects(photo, *, level=2, jpeg_quality=85, white_balance=WHITE_BALANCE, seed=0):
    """Shot + read noise in linear light, a white-balance error, sRGB, 8 bits, JPEG.

    Parameters
    ----------
    photo : (H, W, 3) uint8, sRGB-encoded and noise-free.
    level : {0, 1, 2, 3}
        Key of NOISE_LEVELS (0: no noise). Linear value v holds v * full_well
        electrons; shot noise is Poisson in electrons (seeded), read noise
        Gaussian.
    jpeg_quality : int or None
        cv2.imencode quality (4:2:0 chroma, as cameras store); None keeps PNG codes.
    white_balance : (3,) float
        Gains on linear R, G, B.
    """
    import cv2

    rng = np.random.default_rng(seed)
    lin = photo.astype(np.float64) / 255
    lin = np.where(lin <= 0.04045, lin / 12.92, ((lin + 0.055) / 1.055) ** 2.4)
    lin = lin * np.asarray(white_balance, float)
    if level:
        well, read = NOISE_LEVELS[level]
        electrons = rng.poisson(np.clip(lin, 0, None) * well) + rng.normal(0, read, lin.shape)
        lin = electrons / well
    lin = np.clip(lin, 0, 1)
    enc = np.where(lin <= 0.0031308, lin * 12.92, 1.055 * lin ** (1 / 2.4) - 0.055)
    out = np.clip(np.rint(enc * 255), 0, 255).astype(np.uint8)
    if jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", out[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        assert ok
        out = cv2.imdecode(buf, cv2.IMREAD_COLOR)[:, :, ::-1].copy()
    return out
