"""Render passes recombine into the composite by the docs/format.md §4 equation."""

import numpy as np
import pytest

import shapemaps.render as render


def inputs(seed=0):
    rng = np.random.default_rng(seed)
    h, w = 40, 50
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    sm = np.zeros((h, w, 4), np.float32)
    sm[..., 0] = np.sin(u / 6)
    sm[..., 1] = np.cos(v / 5)
    sm[..., 2] = 0.7
    sm[..., 3] = np.clip((u - 5) / 4, 0, 1)  # antialiased edge, an uncovered strip
    fg = np.dstack([rng.random((h, w, 3)), np.clip((v - 20) / 10, 0, 1)]).astype(np.float32)
    bg = rng.random((60, 80, 3)).astype(np.float32)
    env = rng.random((30, 40, 3)).astype(np.float32)
    return sm, bg, env, fg


@pytest.mark.parametrize("params", [
    {}, {"mirror": True}, {"no_reflection": True}, {"reflection": "plane", "gloss": 2, "translucency": 1.5},
    {"at": (35, -6), "alpha_g": 0.5}, {"linear": True, "a": -0.4},
], ids=["default", "mirror", "no-reflection", "plane-blur", "placed", "linear"])
def test_passes_recombine(params):
    sm, bg, env, fg = inputs()
    passes = render.Compositor(sm, bg, env, fg).render_passes(**params)
    c, f, a = (passes[k][..., None] for k in ("coverage", "fresnel", "alpha"))
    inner = c * (f * passes["reflection"] + (1 - f) * passes["refraction"]) + (1 - c) * passes["background"]
    rebuilt = a * passes["foreground"] + (1 - a) * inner
    if params.get("linear"):
        rebuilt = render.linear_to_srgb(rebuilt)
    # float32 rounding of the blends only (OpenCV's blendLinear, scaled weights): 1e-5
    assert np.abs(rebuilt - passes["composite"]).max() <= 1e-5
    assert passes["coverage"].max() == 1 and passes["coverage"].min() == 0
    if params.get("no_reflection"):
        assert not passes["fresnel"].any()
