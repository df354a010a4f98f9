/* The renderer's compiled per-pixel passes (loaded by render/_compiled.py).
 *
 * 1. The blur pyramid's per-pixel lookup around OpenCV's remap (render/_pyramid.py,
 *    _Window.trilinear).
 * A lookup with a per-pixel blur folds each position into the image by the edge
 * mode, takes the blur's variance to a lower level and the upper one's weight,
 * maps the position into both levels' places in the 16-bit atlas, remaps the atlas
 * twice and blends the two results. Around the remaps that was a dozen OpenCV and
 * NumPy passes over the coverage box (per level three LUTs and two products; two
 * conversions to float and a blend), each writing a frame-sized temporary; here it
 * is one pass before the remaps (`trilinear_maps`, or `moved_maps` from a displacement
 * field, without the positions as arrays) and one after (`blend_levels`, or blended
 * as `mix_layer` reads them). The remaps stay OpenCV's: its SIMD gather beat one written
 * here (measured on one core for two levels over a 0.94 MP box: 47 ms scalar, 31 with
 * SSE2 over a pixel's channels, against 11 ms of CPU for OpenCV's two remaps).
 *
 * 2. The layer's mix c·(f·EI(R) + (1 − f)·BI(T)) + (1 − c)·BI (docs/format.md §4) in one
 *    pass instead of two blends and a copy (render/_composite.py, _refract_reflect).
 *
 * Called through ctypes (which releases the GIL), a band of rows per call, so that
 * the renderer's worker threads share the rows. The Python module at the end only
 * lets setuptools build and install this file as an extension.
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* SSE2 is in every x86-64; elsewhere (ARM) the scalar loops do all (the same values) */
#if defined(__SSE2__) && !defined(SHAPEMAPS_SCALAR)
#define SIMD 1
#include <emmintrin.h>
#else
#define SIMD 0
#endif
#include <math.h>
#include <stdint.h>
#include <string.h>

enum { CLAMP = 0, REFLECT = 1, WRAP = 2 };

/* numpy's float32 mod (the sign of the divisor), as _BlurPyramid._fold computes it */
static inline float mod_f(float x, float n)
{
    float r = fmodf(x, n);
    if (r != 0.0f && ((r < 0.0f) != (n < 0.0f)))
        r += n;
    return r;
}

/* A position brought into [0, n - 1] (clamp) or [-0.5, n - 0.5) (reflect, wrap), as
 * _BlurPyramid._fold does for a whole array; positions already inside are kept. */
static inline float fold(float x, float n, int mode)
{
    if (mode == CLAMP)
        return x < 0.0f ? 0.0f : (x > n - 1.0f ? n - 1.0f : x);
    if (x >= -0.5f && x < n - 0.5f)
        return x;
    if (mode == WRAP)
        return mod_f(x + 0.5f, n) - 0.5f;
    float t = mod_f(x + 0.5f, 2.0f * n); /* half-sample symmetric, period 2n */
    return (t < 2.0f * n - t ? t : 2.0f * n - t) - 0.5f;
}

/* One folded position's two levels (blur σ) and their atlas positions. */
static inline void level_positions(const float *scale, const float *bx, const float *by, float fc, float fr,
                                   float s, float s2max, int small,
                                   float *ac0, float *ar0, float *ac1, float *ar1, float *frac)
{
    float s2 = s * s;
    if (s2 > s2max)
        s2 = s2max;
    /* σ² = m·2^E: lower level E, weight m − 1, read off the float's bits: E + m − 1 as
     * the exponent field less 126 plus the mantissa field·2⁻²³, both exact, rounded once
     * by the sum (as _levels_of_variance's bits·2⁻²³ − 126 in double, rounded once) */
    int32_t bits;
    memcpy(&bits, &s2, sizeof bits);
    float lam = (float)((bits >> 23) - 126) + (float)(bits & 0x7FFFFF) * (1.0f / 8388608.0f);
    if (small) {
        float low = s2 < 1.0f ? s2 : 1.0f;
        lam = lam > low ? lam : low;
    }
    lam = lam > 0.0f ? (lam < 254.0f ? lam : 254.0f) : 0.0f; /* the tables' range, whatever σ (NaN: 0) */
    int k = (int)lam;
    *frac = lam - (float)k;
    *ac0 = bx[k] + fc * scale[k];
    *ar0 = by[k] + fr * scale[k];
    *ac1 = bx[k + 1] + fc * scale[k + 1];
    *ar1 = by[k + 1] + fr * scale[k + 1];
}

/* Rows [r0, r1) of the two levels' atlas positions and the upper one's weight.
 *
 * scale, bx, by: 256 entries per level (_Window._tables): atlas column = bx[k] +
 * col·scale[k], row = by[k] + row·scale[k]. cols, rows, sigma: (h, w) float32, each with
 * its row and column strides in elements. s2max: the largest
 * variance (the top level's); small: whether σ² below 1 occurs. n_rows, n_cols: the
 * image's size, for folding by `mode`. Outputs, (h, w) float32 with row stride w:
 * ac0, ar0 (the lower level), ac1, ar1 (the upper), frac.
 */
void trilinear_maps(const float *scale, const float *bx, const float *by,
                    const float *cols, int64_t cols_rs, int64_t cols_ps, const float *rows, int64_t rows_rs,
                    int64_t rows_ps, const float *sigma, int64_t sigma_rs, int64_t sigma_ps, float s2max, int small,
                    float n_rows, float n_cols, int mode, int64_t r0, int64_t r1, int64_t w,
                    float *ac0, float *ar0, float *ac1, float *ar1, float *frac)
{
    for (int64_t r = r0; r < r1; r++) {
        const float *cr = cols + r * cols_rs, *rr = rows + r * rows_rs, *sr = sigma + r * sigma_rs;
        int64_t o = r * w;
        for (int64_t i = 0; i < w; i++) {
            float fc = fold(cr[i * cols_ps], n_cols, mode), fr = fold(rr[i * rows_ps], n_rows, mode);
            level_positions(scale, bx, by, fc, fr, sr[i * sigma_ps], s2max, small,
                            ac0 + o + i, ar0 + o + i, ac1 + o + i, ar1 + o + i, frac + o + i);
        }
    }
}

/* moved_maps's row, four pixels at a time with SSE2, as far as a whole four and positions
 * that need no folding (clamp folds with min and max) reach; returns where it stopped.
 * Every lane computes what the scalar loop does, in the same order: the same values. */
#if SIMD
static int64_t moved_maps4(const float *scale, const float *bx, const float *by, float grid_c0, float row,
                           const float *dcr, const float *drr, const float *sr, float kc, float kr, float s0,
                           float s1, float s2max, int small, float n_rows, float n_cols, int mode, int64_t w,
                           float *ac0, float *ar0, float *ac1, float *ar1, float *frac, float *b4)
{
    const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
    const __m128 last_c = _mm_set1_ps(n_cols - 1.0f), last_r = _mm_set1_ps(n_rows - 1.0f);
    const __m128 lo_edge = _mm_set1_ps(-0.5f), hi_c = _mm_set1_ps(n_cols - 0.5f), hi_r = _mm_set1_ps(n_rows - 0.5f);
    const __m128 step = _mm_set_ps(3.0f, 2.0f, 1.0f, 0.0f), mant = _mm_set1_ps(1.0f / 8388608.0f);
    __m128 rmin = _mm_set1_ps(INFINITY), rmax = _mm_set1_ps(-INFINITY), cmin = rmin, cmax = rmax;
    int64_t i = 0;
    for (; i + 4 <= w; i += 4) {
        /* (grid_c0 + i) + lane is an integer below 2^24: exact, as the scalar's */
        __m128 cols = _mm_add_ps(_mm_set1_ps(grid_c0 + (float)i), step);
        __m128 fc = _mm_add_ps(cols, _mm_mul_ps(_mm_set1_ps(kc), _mm_loadu_ps(dcr + i)));
        __m128 fr = _mm_add_ps(_mm_set1_ps(row), _mm_mul_ps(_mm_set1_ps(kr), _mm_loadu_ps(drr + i)));
        if (mode == CLAMP) {
            fc = _mm_min_ps(_mm_max_ps(fc, zero), last_c);
            fr = _mm_min_ps(_mm_max_ps(fr, zero), last_r);
        } else { /* inside already, or left to the scalar loop */
            __m128 in = _mm_and_ps(_mm_and_ps(_mm_cmpge_ps(fc, lo_edge), _mm_cmplt_ps(fc, hi_c)),
                                   _mm_and_ps(_mm_cmpge_ps(fr, lo_edge), _mm_cmplt_ps(fr, hi_r)));
            if (_mm_movemask_ps(in) != 0xF)
                break;
        }
        cmin = _mm_min_ps(cmin, fc);
        cmax = _mm_max_ps(cmax, fc);
        rmin = _mm_min_ps(rmin, fr);
        rmax = _mm_max_ps(rmax, fr);
        __m128 sg = _mm_add_ps(_mm_set1_ps(s0), _mm_mul_ps(_mm_set1_ps(s1), _mm_loadu_ps(sr + i)));
        __m128 s2 = _mm_min_ps(_mm_mul_ps(sg, sg), _mm_set1_ps(s2max));
        __m128i bits = _mm_castps_si128(s2);
        __m128 e = _mm_cvtepi32_ps(_mm_sub_epi32(_mm_srli_epi32(bits, 23), _mm_set1_epi32(126)));
        __m128 m = _mm_mul_ps(_mm_cvtepi32_ps(_mm_and_si128(bits, _mm_set1_epi32(0x7FFFFF))), mant);
        __m128 lam = _mm_add_ps(e, m);
        if (small)
            lam = _mm_max_ps(lam, _mm_min_ps(s2, one));
        lam = _mm_min_ps(_mm_max_ps(lam, zero), _mm_set1_ps(254.0f)); /* as the scalar clamp (NaN: 0) */
        __m128i k = _mm_cvttps_epi32(lam);
        _mm_storeu_ps(frac + i, _mm_sub_ps(lam, _mm_cvtepi32_ps(k)));
        int32_t kk[4];
        _mm_storeu_si128((__m128i *)kk, k);
        __m128 sc0 = _mm_set_ps(scale[kk[3]], scale[kk[2]], scale[kk[1]], scale[kk[0]]);
        __m128 sc1 = _mm_set_ps(scale[kk[3] + 1], scale[kk[2] + 1], scale[kk[1] + 1], scale[kk[0] + 1]);
        __m128 x0 = _mm_set_ps(bx[kk[3]], bx[kk[2]], bx[kk[1]], bx[kk[0]]);
        __m128 x1 = _mm_set_ps(bx[kk[3] + 1], bx[kk[2] + 1], bx[kk[1] + 1], bx[kk[0] + 1]);
        __m128 y0 = _mm_set_ps(by[kk[3]], by[kk[2]], by[kk[1]], by[kk[0]]);
        __m128 y1 = _mm_set_ps(by[kk[3] + 1], by[kk[2] + 1], by[kk[1] + 1], by[kk[0] + 1]);
        _mm_storeu_ps(ac0 + i, _mm_add_ps(x0, _mm_mul_ps(fc, sc0)));
        _mm_storeu_ps(ar0 + i, _mm_add_ps(y0, _mm_mul_ps(fr, sc0)));
        _mm_storeu_ps(ac1 + i, _mm_add_ps(x1, _mm_mul_ps(fc, sc1)));
        _mm_storeu_ps(ar1 + i, _mm_add_ps(y1, _mm_mul_ps(fr, sc1)));
    }
    float t[4];
    _mm_storeu_ps(t, rmin);
    b4[0] = fminf(fminf(t[0], t[1]), fminf(t[2], t[3]));
    _mm_storeu_ps(t, rmax);
    b4[1] = fmaxf(fmaxf(t[0], t[1]), fmaxf(t[2], t[3]));
    _mm_storeu_ps(t, cmin);
    b4[2] = fminf(fminf(t[0], t[1]), fminf(t[2], t[3]));
    _mm_storeu_ps(t, cmax);
    b4[3] = fmaxf(fmaxf(t[0], t[1]), fmaxf(t[2], t[3]));
    return i;
}
#else
static int64_t moved_maps4(const float *scale, const float *bx, const float *by, float grid_c0, float row,
                           const float *dcr, const float *drr, const float *sr, float kc, float kr, float s0,
                           float s1, float s2max, int small, float n_rows, float n_cols, int mode, int64_t w,
                           float *ac0, float *ar0, float *ac1, float *ar1, float *frac, float *b4)
{
    (void)scale, (void)bx, (void)by, (void)grid_c0, (void)row, (void)dcr, (void)drr, (void)sr, (void)kc, (void)kr;
    (void)s0, (void)s1, (void)s2max, (void)small, (void)n_rows, (void)n_cols, (void)mode, (void)w, (void)ac0;
    (void)ar0, (void)ac1, (void)ar1, (void)frac;
    b4[0] = b4[2] = INFINITY;
    b4[1] = b4[3] = -INFINITY;
    return 0;
}
#endif

/* trilinear_maps for positions (c0 + j + kc·DC, r0 + i + kr·DR) at pixel (i, j) and blur
 * σ = s0 + s1·S, never formed as arrays (a refraction: the coverage box's pixel grid from
 * background pixel (r0, c0), the displacement field and d·|(x, y)|, render/_composite.py
 * _refraction), with the bounds (rmin, rmax, cmin, cmax) of the folded positions of these
 * rows in bounds[0..3]: the atlas places do not depend on the window the pyramid builds,
 * so it is built after. */
void moved_maps(const float *scale, const float *bx, const float *by, float grid_r0, float grid_c0,
                const float *DC, int64_t dc_rs, int64_t dc_ps, const float *DR, int64_t dr_rs, int64_t dr_ps,
                const float *S, int64_t s_rs, int64_t s_ps, float kc, float kr, float s0, float s1,
                float s2max, int small, float n_rows, float n_cols, int mode, int64_t r0, int64_t r1, int64_t w,
                float *ac0, float *ar0, float *ac1, float *ar1, float *frac, float *bounds)
{
    float rmin = INFINITY, rmax = -INFINITY, cmin = INFINITY, cmax = -INFINITY;
    int packed = dc_ps == 1 && dr_ps == 1 && s_ps == 1;
    for (int64_t r = r0; r < r1; r++) {
        const float *dcr = DC + r * dc_rs, *drr = DR + r * dr_rs, *sr = S + r * s_rs;
        float row = grid_r0 + (float)r; /* integers: exact */
        int64_t o = r * w;
        int64_t i = 0;
        if (packed) {
            float b4[4];
            i = moved_maps4(scale, bx, by, grid_c0, row, dcr, drr, sr, kc, kr, s0, s1, s2max, small, n_rows,
                            n_cols, mode, w, ac0 + o, ar0 + o, ac1 + o, ar1 + o, frac + o, b4);
            rmin = b4[0] < rmin ? b4[0] : rmin;
            rmax = b4[1] > rmax ? b4[1] : rmax;
            cmin = b4[2] < cmin ? b4[2] : cmin;
            cmax = b4[3] > cmax ? b4[3] : cmax;
        }
        for (; i < w; i++) { /* the rest, and strided fields */
            float fc = fold(grid_c0 + (float)i + kc * dcr[i * dc_ps], n_cols, mode);
            float fr = fold(row + kr * drr[i * dr_ps], n_rows, mode);
            cmin = fc < cmin ? fc : cmin;
            cmax = fc > cmax ? fc : cmax;
            rmin = fr < rmin ? fr : rmin;
            rmax = fr > rmax ? fr : rmax;
            level_positions(scale, bx, by, fc, fr, s0 + s1 * sr[i * s_ps], s2max, small,
                            ac0 + o + i, ar0 + o + i, ac1 + o + i, ar1 + o + i, frac + o + i);
        }
    }
    bounds[0] = rmin;
    bounds[1] = rmax;
    bounds[2] = cmin;
    bounds[3] = cmax;
}

/* Rows [r0, r1) of out = ((1 − frac)·lower + frac·upper) / 65535: the two remapped
 * levels (h, w, stored) uint16, contiguous, blended into `channels` ≤ stored float32
 * values per pixel (row and pixel strides of out in elements). */
void blend_levels(const uint16_t *lower, const uint16_t *upper, int64_t stored, int channels,
                  const float *frac, int64_t r0, int64_t r1, int64_t w, float *out, int64_t out_stride,
                  int64_t out_ps)
{
    const float unit = 1.0f / 65535.0f;
    for (int64_t r = r0; r < r1; r++) {
        const uint16_t *a = lower + r * w * stored, *b = upper + r * w * stored;
        const float *t = frac + r * w;
        float *o = out + r * out_stride;
        if (stored == 3 && channels == 3 && out_ps == 3) { /* constant counts: unrolled */
            for (int64_t i = 0; i < w; i++) {
                float u = t[i] * unit, l = unit - u;
                for (int c = 0; c < 3; c++)
                    o[3 * i + c] = l * (float)a[3 * i + c] + u * (float)b[3 * i + c];
            }
        } else if (stored == 4 && channels == 3 && out_ps == 3) {
            for (int64_t i = 0; i < w; i++) {
                float u = t[i] * unit, l = unit - u;
                for (int c = 0; c < 3; c++)
                    o[3 * i + c] = l * (float)a[4 * i + c] + u * (float)b[4 * i + c];
            }
        } else {
            for (int64_t i = 0; i < w; i++) {
                float u = t[i] * unit, l = unit - u;
                for (int c = 0; c < channels; c++)
                    o[out_ps * i + c] = l * (float)a[stored * i + c] + u * (float)b[stored * i + c];
            }
        }
    }
}

static inline float clip_unit(float v)
{
    v = v > 0.0f ? v : 0.0f;
    return v < 1.0f ? v : 1.0f;
}

#if SIMD
/* Four uint16 at p as four floats (SSE2). */
static inline __m128 codes4(const uint16_t *p)
{
    return _mm_cvtepi32_ps(_mm_unpacklo_epi16(_mm_loadl_epi64((const __m128i *)p), _mm_setzero_si128()));
}

/* mix_layer's row for its common inputs (two levels stored as RGBA, Fresnel from tables,
 * packed RGB), a pixel's three channels as one SSE2 vector; the same operations in the
 * same order as the scalar loop, so the same values. A vector reads and writes a fourth
 * float, the next pixel's first: so the row's last pixel is left to the scalar loop, a
 * pixel's write is overwritten by the next pixel's, and the foreground's last column,
 * whose next float may lie beyond its array, is blended one channel at a time. Returns
 * where it stopped. */
static int64_t mix_row4(const float *e, const uint16_t *lo, const uint16_t *up, const float *tr,
                        const uint16_t *tcr, const float *lut0, const float *lut1, float w0, float w1,
                        const float *cr, const float *b, const float *g, const float *ar, float alpha_g,
                        int64_t fc0, int64_t fc1, int clip, int64_t w, float *o)
{
    const float unit = 1.0f / 65535.0f;
    const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
    int64_t i = 0;
    for (; i + 1 < w; i++) {
        float cv = cr[i];
        uint16_t k = tcr[i];
        float fv = lut1 ? w0 * lut0[k] + w1 * lut1[k] : lut0[k];
        float u = tr[i] * unit, l = unit - u;
        __m128 tv = _mm_add_ps(_mm_mul_ps(_mm_set1_ps(l), codes4(lo + 4 * i)),
                               _mm_mul_ps(_mm_set1_ps(u), codes4(up + 4 * i)));
        __m128 inside = _mm_add_ps(_mm_mul_ps(_mm_set1_ps(fv), _mm_loadu_ps(e + 3 * i)),
                                   _mm_mul_ps(_mm_set1_ps(1.0f - fv), tv));
        __m128 v = _mm_add_ps(_mm_mul_ps(_mm_set1_ps(cv), inside),
                              _mm_mul_ps(_mm_set1_ps(1.0f - cv), _mm_loadu_ps(b + 3 * i)));
        if (g && i >= fc0 && i < fc1) {
            float av = alpha_g * ar[i - fc0];
            const float *gi = g + 3 * (i - fc0);
            if (i + 1 < fc1) {
                v = _mm_add_ps(_mm_mul_ps(_mm_set1_ps(av), _mm_loadu_ps(gi)), _mm_mul_ps(_mm_set1_ps(1.0f - av), v));
            } else {
                float x[4];
                _mm_storeu_ps(x, v);
                for (int ch = 0; ch < 3; ch++)
                    x[ch] = av * gi[ch] + (1.0f - av) * x[ch];
                v = _mm_loadu_ps(x);
            }
        }
        if (clip)
            v = _mm_min_ps(_mm_max_ps(v, zero), one);
        _mm_storeu_ps(o + 3 * i, v);
    }
    return i;
}
#else
static int64_t mix_row4(const float *e, const uint16_t *lo, const uint16_t *up, const float *tr,
                        const uint16_t *tcr, const float *lut0, const float *lut1, float w0, float w1,
                        const float *cr, const float *b, const float *g, const float *ar, float alpha_g,
                        int64_t fc0, int64_t fc1, int clip, int64_t w, float *o)
{
    (void)e, (void)lo, (void)up, (void)tr, (void)tcr, (void)lut0, (void)lut1, (void)w0, (void)w1, (void)cr;
    (void)b, (void)g, (void)ar, (void)alpha_g, (void)fc0, (void)fc1, (void)clip, (void)w, (void)o;
    return 0;
}
#endif

/* Rows [r0, r1) of the layer over its coverage box (docs/format.md §4):
 *
 *     v = c·(f·E + (1 − f)·T) + (1 − c)·B    (exactly B where c = 0: E and T are finite)
 *     out = α·FG + (1 − α)·v                 (α = alpha_g·A, only inside the foreground's box)
 *
 * then clipped to [0, 1] if `clip`. E, T, B, FG, out: (h, w, 3) float32; f, c, A: (h, w)
 * float32; each with its row and pixel strides in elements (views: a box of a frame, the
 * RGB of an RGBA image). Where f is NULL it is looked up: f = w0·lut0[t] + w1·lut1[t]
 * (lut1 NULL: lut0[t]) for the uint16 codes t of tc, from tables of 65536 (Fresnel's
 * curves, render/_composite.py _fresnel: during a drag on a, the two ends'). T may
 * instead be two remapped levels (T NULL): lower, upper (h, w, stored) uint16 codes,
 * contiguous, and the upper one's weight frac (h, w), blended as blend_levels does (the
 * same values). FG and A (or NULL) cover the rows [fr0, fr1) and columns [fc0, fc1) of
 * the box, from their first element. Memory, not arithmetic, bounds this pass: what
 * counts is that it reads each input once.
 */
void mix_layer(const float *E, int64_t e_rs, int64_t e_ps, const float *T, int64_t t_rs, int64_t t_ps,
               const uint16_t *lower, const uint16_t *upper, int64_t stored, const float *frac,
               const float *f, int64_t f_rs, int64_t f_ps, const uint16_t *tc, int64_t tc_rs, int64_t tc_ps,
               const float *lut0, const float *lut1, float w0, float w1, const float *c, int64_t c_rs, int64_t c_ps,
               const float *B, int64_t b_rs, int64_t b_ps,
               const float *FG, int64_t g_rs, int64_t g_ps, const float *A, int64_t a_rs, int64_t a_ps,
               float alpha_g, int64_t fr0, int64_t fr1, int64_t fc0, int64_t fc1, int clip,
               int64_t r0, int64_t r1, int64_t w, float *out, int64_t o_rs, int64_t o_ps)
{
    const float unit = 1.0f / 65535.0f;
    int packed = !T && stored == 4 && !f && tc_ps == 1 && c_ps == 1 && e_ps == 3 && b_ps == 3 && o_ps == 3
                 && (!FG || (g_ps == 3 && a_ps == 1));
    for (int64_t r = r0; r < r1; r++) {
        const float *e = E + r * e_rs, *b = B + r * b_rs, *cr = c + r * c_rs;
        const float *fr = f ? f + r * f_rs : NULL, *t = T ? T + r * t_rs : NULL;
        const uint16_t *tcr = f ? NULL : tc + r * tc_rs;
        const uint16_t *lo = T ? NULL : lower + r * w * stored, *up = T ? NULL : upper + r * w * stored;
        const float *tr = T ? NULL : frac + r * w;
        int painted = FG && r >= fr0 && r < fr1 && fc1 > fc0;
        const float *g = painted ? FG + (r - fr0) * g_rs : NULL, *ar = painted ? A + (r - fr0) * a_rs : NULL;
        float *o = out + r * o_rs;
        int64_t i = 0;
        if (packed)
            i = mix_row4(e, lo, up, tr, tcr, lut0, lut1, w0, w1, cr, b, painted ? g : NULL, ar, alpha_g, fc0, fc1,
                         clip, w, o);
        for (; i < w; i++) { /* the rest, and strided or other inputs */
            float cv = cr[i * c_ps], fv;
            if (fr) {
                fv = fr[i * f_ps];
            } else {
                uint16_t k = tcr[i * tc_ps];
                fv = lut1 ? w0 * lut0[k] + w1 * lut1[k] : lut0[k];
            }
            const float *ei = e + i * e_ps, *bi = b + i * b_ps;
            float tv[3], v[3];
            if (t) {
                for (int ch = 0; ch < 3; ch++)
                    tv[ch] = t[i * t_ps + ch];
            } else {
                float u = tr[i] * unit, l = unit - u;
                for (int ch = 0; ch < 3; ch++)
                    tv[ch] = l * (float)lo[stored * i + ch] + u * (float)up[stored * i + ch];
            }
            for (int ch = 0; ch < 3; ch++)
                v[ch] = cv * (fv * ei[ch] + (1.0f - fv) * tv[ch]) + (1.0f - cv) * bi[ch];
            if (painted && i >= fc0 && i < fc1) {
                float av = alpha_g * ar[(i - fc0) * a_ps];
                const float *gi = g + (i - fc0) * g_ps;
                for (int ch = 0; ch < 3; ch++)
                    v[ch] = av * gi[ch] + (1.0f - av) * v[ch];
            }
            float *oi = o + i * o_ps;
            for (int ch = 0; ch < 3; ch++)
                oi[ch] = clip ? clip_unit(v[ch]) : v[ch];
        }
    }
}

/* The kernels' interface version (render/_compiled.py ABI): a mismatch means an extension
 * built from another version of this file, which the loader refuses. */
int kernels_abi(void)
{
    return 5;
}

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "The renderer's compiled per-pixel passes; called through ctypes (render/_compiled.py).", -1, NULL,
};

PyMODINIT_FUNC PyInit__kernels(void)
{
    return PyModule_Create(&module);
}
