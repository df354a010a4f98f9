"""The raster backend: OpenGL offscreen (EGL, Mesa) with depth peeling.

pyrender provides the headless context (``pyrender.platforms.egl``); the
drawing is two tiny GLSL programs of our own, because pyrender's renderer
reads colour back as 8 bits, converts an orthographic depth buffer with the
perspective formula, and cannot peel. Each pass writes, per sample, the
window depth (linear under our orthographic mapping), whether the face looks
at the viewer (``gl_FrontFacing``) and the face index (``gl_PrimitiveID``),
all as float32; pass k discards every fragment not behind pass k-1's.
Coverage follows OpenGL's rasterisation rules at the sample centres, which
are exactly the ray backends' N x N sample positions (the image is drawn at
N times the resolution, without multisampling).
"""

import os

import numpy as np

from ...render import ShapemapError

from ._hits import inside_length
from ._rays import RayTrace

_MAX_LAYERS = 64
_CHUNK = 1 << 18

_VERTEX = """#version 330 core
layout(location = 0) in vec3 position;
void main() { gl_Position = vec4(position, 1.0); }
"""
_FRAGMENT = """#version 330 core
uniform sampler2D previous;
uniform int peel;
out vec4 result;
void main() {
    if (peel != 0 && gl_FragCoord.z <= texelFetch(previous, ivec2(gl_FragCoord.xy), 0).r)
        discard;
    result = vec4(gl_FragCoord.z, gl_FrontFacing ? 1.0 : -1.0, float(gl_PrimitiveID), 1.0);
}
"""


def _gl():
    """Import PyOpenGL on the EGL platform (headless), or say why not."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    try:
        import OpenGL.platform
        from OpenGL import GL
        from pyrender.platforms.egl import EGLPlatform
    except Exception as exc:  # a missing libEGL raises all kinds of errors
        raise ImportError(f"the raster backend needs PyOpenGL, pyrender and libEGL "
                          f"(scripts/install-system-deps.sh): {exc}") from exc
    name = type(OpenGL.platform.PLATFORM).__name__
    if "EGL" not in name:
        raise ImportError(f"the raster backend needs PyOpenGL's EGL platform but OpenGL was "
                          f"already loaded with {name}; set PYOPENGL_PLATFORM=egl first")
    return GL, EGLPlatform


def raster_available():
    """True if an EGL context can be made here."""
    try:
        GL, EGLPlatform = _gl()
        plat = EGLPlatform(1, 1)
        plat.init_context()
        plat.make_current()
        _release(plat)
        return True
    except Exception:
        return False


def _release(plat):
    """Destroy our EGL context but leave the display initialised: pyrender's own
    ``delete_context`` calls eglTerminate, which would break any other EGL
    context of this process on the same device (another OffscreenRenderer);
    the platform's ``__del__`` calls it too, so it is disarmed here."""
    from OpenGL.EGL import EGL_NO_CONTEXT, EGL_NO_SURFACE, eglDestroyContext, eglMakeCurrent

    if plat._egl_context is not None:
        eglMakeCurrent(plat._egl_display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT)
        eglDestroyContext(plat._egl_display, plat._egl_context)
    plat._egl_context = None
    plat._egl_display = None


def _program(GL):
    def stage(kind, src):
        sh = GL.glCreateShader(kind)
        GL.glShaderSource(sh, src)
        GL.glCompileShader(sh)
        if not GL.glGetShaderiv(sh, GL.GL_COMPILE_STATUS):
            raise RuntimeError(GL.glGetShaderInfoLog(sh).decode())
        return sh

    prog = GL.glCreateProgram()
    for kind, src in ((GL.GL_VERTEX_SHADER, _VERTEX), (GL.GL_FRAGMENT_SHADER, _FRAGMENT)):
        GL.glAttachShader(prog, stage(kind, src))
    GL.glLinkProgram(prog)
    if not GL.glGetProgramiv(prog, GL.GL_LINK_STATUS):
        raise RuntimeError(GL.glGetProgramInfoLog(prog).decode())
    return prog


def _texture(GL, w, h):
    tex = GL.glGenTextures(1)
    GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
    GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA32F, w, h, 0, GL.GL_RGBA, GL.GL_FLOAT, None)
    for p in (GL.GL_TEXTURE_MIN_FILTER, GL.GL_TEXTURE_MAG_FILTER):
        GL.glTexParameteri(GL.GL_TEXTURE_2D, p, GL.GL_NEAREST)
    return tex


def _peel(GL, ndc, faces, w, h, max_layers, progress):
    """Draw and peel; yields (h, w, 4) float32 layers (depth, facing, face, written)."""
    limit = int(GL.glGetIntegerv(GL.GL_MAX_TEXTURE_SIZE))
    if max(w, h) > limit:
        raise ShapemapError(f"the raster backend draws at size x samples = {w}x{h}, more than "
                            f"this OpenGL's limit of {limit}; lower --size or --samples")
    prog = _program(GL)
    vao = GL.glGenVertexArrays(1)
    GL.glBindVertexArray(vao)
    vbo, ebo = GL.glGenBuffers(2)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, vbo)
    GL.glBufferData(GL.GL_ARRAY_BUFFER, ndc.nbytes, ndc, GL.GL_STATIC_DRAW)
    GL.glEnableVertexAttribArray(0)
    GL.glVertexAttribPointer(0, 3, GL.GL_FLOAT, GL.GL_FALSE, 0, None)
    GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, ebo)
    GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, faces.nbytes, faces, GL.GL_STATIC_DRAW)

    tex = [_texture(GL, w, h), _texture(GL, w, h)]
    depth = GL.glGenRenderbuffers(1)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
    GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT32F, w, h)
    fbo = GL.glGenFramebuffers(1)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
    GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, depth)

    GL.glUseProgram(prog)
    GL.glUniform1i(GL.glGetUniformLocation(prog, "previous"), 0)
    loc_peel = GL.glGetUniformLocation(prog, "peel")
    GL.glViewport(0, 0, w, h)
    GL.glDisable(GL.GL_CULL_FACE)
    GL.glDisable(GL.GL_BLEND)
    GL.glEnable(GL.GL_DEPTH_TEST)
    GL.glDepthFunc(GL.GL_LESS)
    GL.glClearDepth(1.0)
    GL.glClearColor(2.0, 0.0, -1.0, 0.0)  # depth 2 > any: peels nothing behind an empty sample
    try:
        for layer in range(max_layers):
            GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D,
                                      tex[layer % 2], 0)
            if GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) != GL.GL_FRAMEBUFFER_COMPLETE:
                raise RuntimeError("incomplete OpenGL framebuffer")
            GL.glActiveTexture(GL.GL_TEXTURE0)
            GL.glBindTexture(GL.GL_TEXTURE_2D, tex[(layer + 1) % 2])
            GL.glUniform1i(loc_peel, int(layer > 0))
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
            GL.glDrawElements(GL.GL_TRIANGLES, faces.size, GL.GL_UNSIGNED_INT, None)
            GL.glFinish()
            GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
            buf = GL.glReadPixels(0, 0, w, h, GL.GL_RGBA, GL.GL_FLOAT)
            img = np.frombuffer(buf, np.float32).reshape(h, w, 4)[::-1]
            if not (img[:, :, 3] > 0).any():
                return
            if progress is not None and layer == 0:
                progress(w * h)
            yield img
    finally:
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        GL.glDeleteFramebuffers(1, [fbo])
        GL.glDeleteRenderbuffers(1, [depth])
        GL.glDeleteTextures(tex)
        GL.glDeleteBuffers(2, [vbo, ebo])
        GL.glDeleteVertexArrays(1, [vao])
        GL.glDeleteProgram(prog)


def trace_raster(mesh, rotation, size, window, samples, *, thickness=True, progress=None,
                 max_layers=_MAX_LAYERS):
    """Rasterise the view: first-layer faces per sample and depth-peeled thickness.

    Same signature, result and sampling as :func:`_rays.trace_rays`: the
    first layer at N x the resolution gives faces and coverage; thickness
    is peeled there (silhouette pixels) and once more at 1 x (pixel centres).
    """
    W, H = size
    N = samples
    w, h = W * N, H * N
    if len(mesh.faces) >= 1 << 24:
        raise ShapemapError("the raster backend handles fewer than 16,777,216 faces")
    x0, x1, y0, y1 = window
    v = mesh.vertices @ rotation.T
    zlo, zhi = float(v[:, 2].min()), float(v[:, 2].max())
    pad = 1e-3 * max(zhi - zlo, float(mesh.scale))
    zlo, zhi = zlo - pad, zhi + pad
    ndc = np.empty((len(v), 3), np.float32)
    ndc[:, 0] = 2 * (v[:, 0] - x0) / (x1 - x0) - 1
    ndc[:, 1] = 2 * (v[:, 1] - y0) / (y1 - y0) - 1
    ndc[:, 2] = 1 - 2 * (v[:, 2] - zlo) / (zhi - zlo)  # near (large z) -> -1
    faces = np.ascontiguousarray(mesh.faces, dtype=np.uint32)

    GL, EGLPlatform = _gl()
    plat = EGLPlatform(1, 1)
    plat.init_context()
    try:
        plat.make_current()
        face, fine = _draw(GL, ndc, faces, w, h, max_layers if thickness else 1, progress)
        centre = None
        if thickness and N > 1:
            centre = _draw(GL, ndc, faces, W, H, max_layers, None)[1]
    finally:
        _release(plat)
    thick = np.zeros((H, W))
    repaired = np.zeros((H, W), bool)
    if not thickness:
        return RayTrace(face, thick, repaired, w * h, 0, 0)
    # as the ray backends do: the centre of a fully covered pixel, every hitting
    # sample of a pixel on the silhouette
    hit = face >= 0
    count = hit.reshape(H, N, W, N).sum(axis=(1, 3))
    full = count == N * N
    partial = hit & ~np.repeat(np.repeat(full, N, axis=0), N, axis=1)
    (si, sj), (fi, fj) = np.nonzero(partial), np.nonzero(full)
    if centre is None:
        centre = fine
    length = np.concatenate([centre[0][fi, fj], fine[0][si, sj]]) * (zhi - zlo)
    bad = np.concatenate([centre[1][fi, fj], fine[1][si, sj]])
    pix = np.concatenate([fi * W + fj, (si // N) * W + sj // N])
    n_per = np.bincount(pix, minlength=H * W)
    thick = (np.bincount(pix, weights=length, minlength=H * W) / np.maximum(n_per, 1)).reshape(H, W)
    repaired = (np.bincount(pix, weights=bad, minlength=H * W) > 0).reshape(H, W)
    if progress is not None:
        progress(W * H)
    return RayTrace(face, thick, repaired, w * h, int(len(pix)), int(bad.sum()))


def _draw(GL, ndc, faces, w, h, max_layers, progress):
    """Peel a (h, w) image: the first layer's faces, and per sample the length
    inside (in window-depth units) and whether it was repaired."""
    depths, signs, face = [], [], None
    for img in _peel(GL, ndc, faces, w, h, max_layers, progress):
        written = img[:, :, 3] > 0
        if face is None:
            face = np.where(written, np.rint(img[:, :, 2]), -1).astype(np.int64)
        depths.append(np.where(written, img[:, :, 0], 0).astype(np.float32))
        signs.append(np.where(written, img[:, :, 1], 0).astype(np.int8))
    if face is None:
        face = np.full((h, w), -1, np.int64)
    length = np.zeros((h, w))
    bad = np.zeros((h, w), bool)
    si, sj = np.nonzero(face >= 0)
    if not len(si):
        return face, (length, bad)
    t_stack = np.stack(depths, axis=-1)[si, sj]
    s_stack = np.stack(signs, axis=-1)[si, sj]
    for lo in range(0, len(si), _CHUNK):
        sl = slice(lo, lo + _CHUNK)
        ln, bd = inside_length(t_stack[sl].astype(np.float64), s_stack[sl])
        length[si[sl], sj[sl]] = ln
        bad[si[sl], sj[sl]] = bd
    return face, (length, bad)
