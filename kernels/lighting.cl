/* OpenGL's fixed-function per-vertex lighting (../shared/LIGHTING.md), in
 * OpenCL C. layout.h comes first in the program: it defines the job and light
 * records the host packs.
 *
 * Each work-item lights FFL_WIDTH consecutive vertices as one vector ("real"
 * is floatN): PoCL does not vectorize across work-items through the loop over
 * lights, so the kernel is written in explicit vector types over
 * structure-of-arrays data. Per-light constants (colors, normalized
 * directions, cosines) are computed once per job on the host.
 *
 * The equation is written factored: light colors are summed per vertex with
 * their scalar weights, and the material multiplies the sums at the end,
 *     c = e_cm + a_cm·(a_cs + Σ att·spot·a_cli) + d_cm·Σ att·spot·(n⊙VP)·d_cli
 *              + s_cm·Σ att·spot·f·(n⊙ĥ)^s_rm·s_cli
 * which equals LIGHTING.md's form term by term, lets color material replace
 * any material property per vertex, and costs the same.
 *
 * Build options (-D): FFL_WIDTH (1, 4, 8, 16), FFL_FEATURES (FFL_FEATURE_*
 * bits; a feature off is compiled out), FFL_UNORM8 (0: float32 colors, 1: 8-bit).
 */

#ifndef FFL_WIDTH
#define FFL_WIDTH 16
#endif
#ifndef FFL_FEATURES
#define FFL_FEATURES FFL_FEATURE_ALL
#endif
#ifndef FFL_UNORM8
#define FFL_UNORM8 0
#endif
#define HAS(feature) ((FFL_FEATURES & (feature)) != 0)

/* ---- vector types and packed xyz / rgba access ------------------------- */

#ifdef cl_khr_fp64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#define FFL_DOUBLE 1
#else
#define FFL_DOUBLE 0
#endif

#if FFL_WIDTH == 16
typedef float16 real;
typedef int16 mask; /* also the integer vector */
typedef uchar16 ureal;
#define CONVERT_UNORM(x) convert_uchar16_sat_rte(x)
#define AS_REAL(x) as_float16(x)
#define AS_INT(x) as_int16(x)
#define TO_REAL(x) convert_float16(x)
#define TO_INT(x) convert_int16(x)
#if FFL_DOUBLE
typedef double16 dreal;
typedef long16 lreal;
#define AS_DREAL(x) as_double16(x)
#define AS_LONG(x) as_long16(x)
#define LONG_TO_DREAL(x) convert_double16(x)
#define DREAL_TO_INT(x) convert_int16(x)
#define LMASK(x) convert_int16(x) /* a double comparison as a float-sized mask */
#define TO_DREAL(x) convert_double16(x)
#define FROM_DREAL(x) convert_float16(x)
#endif
#elif FFL_WIDTH == 8
typedef float8 real;
typedef int8 mask;
typedef uchar8 ureal;
#define CONVERT_UNORM(x) convert_uchar8_sat_rte(x)
#define AS_REAL(x) as_float8(x)
#define AS_INT(x) as_int8(x)
#define TO_REAL(x) convert_float8(x)
#define TO_INT(x) convert_int8(x)
#if FFL_DOUBLE
typedef double8 dreal;
typedef long8 lreal;
#define AS_DREAL(x) as_double8(x)
#define AS_LONG(x) as_long8(x)
#define LONG_TO_DREAL(x) convert_double8(x)
#define DREAL_TO_INT(x) convert_int8(x)
#define LMASK(x) convert_int8(x) /* a double comparison as a float-sized mask */
#define TO_DREAL(x) convert_double8(x)
#define FROM_DREAL(x) convert_float8(x)
#endif
#elif FFL_WIDTH == 4
typedef float4 real;
typedef int4 mask;
typedef uchar4 ureal;
#define CONVERT_UNORM(x) convert_uchar4_sat_rte(x)
#define AS_REAL(x) as_float4(x)
#define AS_INT(x) as_int4(x)
#define TO_REAL(x) convert_float4(x)
#define TO_INT(x) convert_int4(x)
#if FFL_DOUBLE
typedef double4 dreal;
typedef long4 lreal;
#define AS_DREAL(x) as_double4(x)
#define AS_LONG(x) as_long4(x)
#define LONG_TO_DREAL(x) convert_double4(x)
#define DREAL_TO_INT(x) convert_int4(x)
#define LMASK(x) convert_int4(x) /* a double comparison as a float-sized mask */
#define TO_DREAL(x) convert_double4(x)
#define FROM_DREAL(x) convert_float4(x)
#endif
#elif FFL_WIDTH == 1
typedef float real;
typedef int mask;
typedef uchar ureal;
#define CONVERT_UNORM(x) convert_uchar_sat_rte(x)
#define AS_REAL(x) as_float(x)
#define AS_INT(x) as_int(x)
#define TO_REAL(x) convert_float(x)
#define TO_INT(x) convert_int(x)
#if FFL_DOUBLE
typedef double dreal;
typedef long lreal;
#define AS_DREAL(x) as_double(x)
#define AS_LONG(x) as_long(x)
#define LONG_TO_DREAL(x) convert_double(x)
#define DREAL_TO_INT(x) convert_int(x)
#define LMASK(x) convert_int(x) /* a double comparison as a float-sized mask */
#define TO_DREAL(x) convert_double(x)
#define FROM_DREAL(x) convert_float(x)
#endif
#else
#error "FFL_WIDTH must be 1, 4, 8 or 16"
#endif

typedef struct {
    real x, y, z;
} vec3r;

/* any(lane): vector comparisons give -1 per true lane, scalar ones give 1. */
#if FFL_WIDTH == 1
#define ANY(m) (m)
#else
#define ANY(m) any(m)
#endif

/* FFL_WIDTH packed xyz triples (a float3 array would be 16 bytes a vertex:
 * the data is read as floats, never through a float3 pointer). */
static inline vec3r load_xyz(__global const float* p, int chunk) {
    vec3r v;
#if FFL_WIDTH == 16
    const __global float* q = p + 48 * (size_t)chunk;
    const float16 a = vload16(0, q), b = vload16(1, q), c = vload16(2, q);
    v.x = (float16)(a.s0, a.s3, a.s6, a.s9, a.sc, a.sf, b.s2, b.s5, b.s8, b.sb, b.se, c.s1, c.s4, c.s7, c.sa, c.sd);
    v.y = (float16)(a.s1, a.s4, a.s7, a.sa, a.sd, b.s0, b.s3, b.s6, b.s9, b.sc, b.sf, c.s2, c.s5, c.s8, c.sb, c.se);
    v.z = (float16)(a.s2, a.s5, a.s8, a.sb, a.se, b.s1, b.s4, b.s7, b.sa, b.sd, c.s0, c.s3, c.s6, c.s9, c.sc, c.sf);
#elif FFL_WIDTH == 8
    const __global float* q = p + 24 * (size_t)chunk;
    const float8 a = vload8(0, q), b = vload8(1, q), c = vload8(2, q);
    v.x = (float8)(a.s0, a.s3, a.s6, b.s1, b.s4, b.s7, c.s2, c.s5);
    v.y = (float8)(a.s1, a.s4, a.s7, b.s2, b.s5, c.s0, c.s3, c.s6);
    v.z = (float8)(a.s2, a.s5, b.s0, b.s3, b.s6, c.s1, c.s4, c.s7);
#elif FFL_WIDTH == 4
    const __global float* q = p + 12 * (size_t)chunk;
    const float4 a = vload4(0, q), b = vload4(1, q), c = vload4(2, q);
    v.x = (float4)(a.s0, a.s3, b.s2, c.s1);
    v.y = (float4)(a.s1, b.s0, b.s3, c.s2);
    v.z = (float4)(a.s2, b.s1, c.s0, c.s3);
#else
    const float3 a = vload3(chunk, p);
    v.x = a.x;
    v.y = a.y;
    v.z = a.z;
#endif
    return v;
}

typedef struct {
    real r, g, b, a;
} color4r;

static inline color4r load_rgba(__global const float* p, int chunk) {
    color4r c;
#if FFL_WIDTH == 16
    const __global float* q = p + 64 * (size_t)chunk;
    const float16 a = vload16(0, q), b = vload16(1, q), d = vload16(2, q), e = vload16(3, q);
    c.r = (float16)(a.s048c, b.s048c, d.s048c, e.s048c);
    c.g = (float16)(a.s159d, b.s159d, d.s159d, e.s159d);
    c.b = (float16)(a.s26ae, b.s26ae, d.s26ae, e.s26ae);
    c.a = (float16)(a.s37bf, b.s37bf, d.s37bf, e.s37bf);
#elif FFL_WIDTH == 8
    const __global float* q = p + 32 * (size_t)chunk;
    const float16 a = vload16(0, q), b = vload16(1, q);
    c.r = (float8)(a.s048c, b.s048c);
    c.g = (float8)(a.s159d, b.s159d);
    c.b = (float8)(a.s26ae, b.s26ae);
    c.a = (float8)(a.s37bf, b.s37bf);
#elif FFL_WIDTH == 4
    const float16 a = vload16(chunk, p);
    c.r = a.s048c;
    c.g = a.s159d;
    c.b = a.s26ae;
    c.a = a.s37bf;
#else
    const float4 a = vload4(chunk, p);
    c.r = a.x;
    c.g = a.y;
    c.b = a.z;
    c.a = a.w;
#endif
    return c;
}

#define RGBA(i) c.r.s##i, c.g.s##i, c.b.s##i, c.a.s##i

#if FFL_UNORM8
typedef uchar out_t;
/* GL's float to unorm8 conversion, round(c · 255); c is clamped already. */
static inline void store_rgba(__global uchar* p, int chunk, color4r f) {
    struct {
        ureal r, g, b, a;
    } c;
    c.r = CONVERT_UNORM(f.r * 255.0f);
    c.g = CONVERT_UNORM(f.g * 255.0f);
    c.b = CONVERT_UNORM(f.b * 255.0f);
    c.a = CONVERT_UNORM(f.a * 255.0f);
#if FFL_WIDTH == 16
    __global uchar* q = p + 64 * (size_t)chunk;
    vstore16((uchar16)(RGBA(0), RGBA(1), RGBA(2), RGBA(3)), 0, q);
    vstore16((uchar16)(RGBA(4), RGBA(5), RGBA(6), RGBA(7)), 1, q);
    vstore16((uchar16)(RGBA(8), RGBA(9), RGBA(a), RGBA(b)), 2, q);
    vstore16((uchar16)(RGBA(c), RGBA(d), RGBA(e), RGBA(f)), 3, q);
#elif FFL_WIDTH == 8
    __global uchar* q = p + 32 * (size_t)chunk;
    vstore16((uchar16)(RGBA(0), RGBA(1), RGBA(2), RGBA(3)), 0, q);
    vstore16((uchar16)(RGBA(4), RGBA(5), RGBA(6), RGBA(7)), 1, q);
#elif FFL_WIDTH == 4
    vstore16((uchar16)(RGBA(0), RGBA(1), RGBA(2), RGBA(3)), chunk, p);
#else
    vstore4((uchar4)(c.r, c.g, c.b, c.a), chunk, p);
#endif
}
#else
typedef float out_t;
static inline void store_rgba(__global float* p, int chunk, color4r c) {
#if FFL_WIDTH == 16
    __global float* q = p + 64 * (size_t)chunk;
    vstore16((float16)(RGBA(0), RGBA(1), RGBA(2), RGBA(3)), 0, q);
    vstore16((float16)(RGBA(4), RGBA(5), RGBA(6), RGBA(7)), 1, q);
    vstore16((float16)(RGBA(8), RGBA(9), RGBA(a), RGBA(b)), 2, q);
    vstore16((float16)(RGBA(c), RGBA(d), RGBA(e), RGBA(f)), 3, q);
#elif FFL_WIDTH == 8
    __global float* q = p + 32 * (size_t)chunk;
    vstore16((float16)(RGBA(0), RGBA(1), RGBA(2), RGBA(3)), 0, q);
    vstore16((float16)(RGBA(4), RGBA(5), RGBA(6), RGBA(7)), 1, q);
#elif FFL_WIDTH == 4
    vstore16((float16)(RGBA(0), RGBA(1), RGBA(2), RGBA(3)), chunk, p);
#else
    vstore4((float4)(c.r, c.g, c.b, c.a), chunk, p);
#endif
}
#endif

/* ---- LIGHTING.md's notation --------------------------------------------- */

static inline real dot3(vec3r a, vec3r b) { return fma(a.x, b.x, fma(a.y, b.y, a.z * b.z)); }
static inline real dot3u(vec3r a, float3 b) { return fma(a.x, b.x, fma(a.y, b.y, a.z * b.z)); }

/* |a × b|², for Lagrange's identity (a·b)² = |a|²|b|² − |a × b|². */
static inline real cross2(vec3r a, vec3r b) {
    const real x = fma(a.y, b.z, -a.z * b.y), y = fma(a.z, b.x, -a.x * b.z), z = fma(a.x, b.y, -a.y * b.x);
    return fma(x, x, fma(y, y, z * z));
}
static inline real cross2u(vec3r a, float3 b) {
    const real x = fma(a.y, b.z, -a.z * b.y), y = fma(a.z, b.x, -a.x * b.z), z = fma(a.x, b.y, -a.y * b.x);
    return fma(x, x, fma(y, y, z * z));
}

/* 1/|v|, and 0 for a zero-length v: normalizing a zero vector gives zero. */
static inline real inv_length(real len2) { return select((real)0.0f, rsqrt(len2), len2 > 0.0f); }

/* ---- powers ------------------------------------------------------------
 * x^e = exp2(e · log2 x) in plain vector arithmetic: PoCL's log2 looks up a
 * table lane by lane, three quarters of the kernel's time.
 *
 * Accuracy: exponents up to 128 multiply the base's relative error by 128,
 * so a base computed as a dot product of rounded unit vectors would lose
 * 1e-5 near x = 1, just where x^e matters. The base therefore arrives as its
 * deficit 1 − x² = sin²θ, computed from a cross product (Lagrange's
 * identity: (a·b)² = |a|²|b|² − |a × b|²), whose relative error stays small
 * as x → 1; log2 x² is then taken without forming 1 − sin²θ. Far from x = 1
 * the dot product is the accurate one, and is used instead. */

/* log2(1 + f) for f in [√½ − 1, √2 − 1]: 2·atanh(s)/ln 2 with s = f/(2 + f). */
static inline real log2_1p_reduced(real f) {
    const real s = f / (2.0f + f);
    const real z = s * s;
    real p = fma(z, 1.0f / 11.0f, 1.0f / 9.0f);
    p = fma(z, p, 1.0f / 7.0f);
    p = fma(z, p, 1.0f / 5.0f);
    p = fma(z, p, 1.0f / 3.0f);
    p = fma(z, p, 1.0f);
    return 2.8853900817779268f * s * p; /* 2/ln 2 */
}

/* log2 x for x >= 0 (−inf at 0), given with its deficit 1 − x: near x = 1
 * the deficit, exact where x − 1 would be rounded, carries the precision. */
static inline real log2_deficit(real x, real deficit) {
    const mask tiny = x < FLT_MIN; /* scale subnormals into the normal range */
    const real xs = select(x, x * 16777216.0f, tiny);
    const mask bits = AS_INT(xs);
    mask k = ((bits >> 23) & 0xff) - 127 - (tiny & 24);
    real m = AS_REAL((bits & 0x007fffff) | 0x3f800000); /* x = m · 2^k, m in [1, 2) */
    const mask big = m > 1.41421356f;
    m = select(m, 0.5f * m, big);
    k = select(k, k + 1, big);
    const mask near_one = (deficit > -0.41421356f) & (deficit < 0.29289322f);
    const real f = select(m - 1.0f, -deficit, near_one);
    k = select(k, (mask)0, near_one);
    return select(TO_REAL(k) + log2_1p_reduced(f), (real)(-INFINITY), x <= 0.0f);
}

/* log2 of a squared cosine c² = 1 − s², from whichever of c² and s² is
 * the accurate one: s² (a cross product) near c² = 1, c² (a dot product)
 * elsewhere. */
static inline real log2_cos2(real c2, real s2) {
    const mask small_angle = s2 < 0.5f;
    return log2_deficit(select(c2, 1.0f - s2, small_angle), select(1.0f - c2, s2, small_angle));
}

/* 2^y = p · 2^k with p in [√½, √2] and an integer k. */
typedef struct {
    real p;
    mask k;
} split_power;

static inline split_power exp2_split(real y) {
    y = fmin(fmax(y, -300.0f), 300.0f);
    const real k = rint(y);
    const real t = (y - k) * 0.69314718055994531f; /* |t| <= ln2 / 2 */
    real p = fma(t, 1.0f / 5040.0f, 1.0f / 720.0f);
    p = fma(t, p, 1.0f / 120.0f);
    p = fma(t, p, 1.0f / 24.0f);
    p = fma(t, p, 1.0f / 6.0f);
    p = fma(t, p, 0.5f);
    p = fma(t, p, 1.0f);
    split_power r;
    r.p = fma(t, p, 1.0f);
    r.k = TO_INT(k);
    return r;
}

/* x · 2^k, underflowing to 0 and overflowing to +inf. */
static inline real scale2(real x, mask k) {
    k = clamp(k, -252, 254);
    const mask k1 = k >> 1, k2 = k - k1; /* in two steps: each within float's range */
    return x * AS_REAL((k1 + 127) << 23) * AS_REAL((k2 + 127) << 23);
}

static inline real exp2_vector(real y) {
    const split_power s = exp2_split(y);
    return scale2(s.p, s.k);
}

/* x^e for an integer e (the same for every lane), x ≥ 0 given as x² = c2
 * and its deficit s2 = 1 − x²: binary powers, carried as the deficit while
 * it is small (squaring 1 − w is 1 − w(2 − w), no rounding of 1 − w) and as
 * the value once the deficit passes ½ (where 1 − w is exact). */
typedef struct {
    real w, y; /* deficit, value */
} power_pair;

static inline power_pair pair_square(power_pair p) {
    power_pair r;
    r.w = p.w * (2.0f - p.w);
    r.y = select(p.y * p.y, 1.0f - r.w, r.w < 0.5f);
    return r;
}

static inline power_pair pair_times(power_pair a, power_pair b) {
    power_pair r;
    r.w = fma(-a.w, b.w, a.w + b.w);
    r.y = select(a.y * b.y, 1.0f - r.w, r.w < 0.5f);
    return r;
}

/* How x^e is taken, by the exponent e (rounding of the base is amplified
 * e/2 times): up to FFL_DIRECT_POWER_MAX from x² as a dot product gives it
 * (a few ulps); up to FFL_PLAIN_POWER_MAX by plain squaring of x² taken as
 * 1 − s2 near 1 (s2 from a cross product); above, squaring the deficit
 * itself. Each stays under 3e-6. */
#define FFL_DIRECT_POWER_MAX 16
#define FFL_PLAIN_POWER_MAX 32

/* x^e by plain squaring of x² (e the same for every lane). */
static inline real power_of_square(real x2, int e) {
    real r = (e & 1) ? sqrt(x2) : (real)1.0f, p = x2;
    for (int k = e >> 1; k != 0; k >>= 1) {
        if (k & 1) r *= p;
        if (k > 1) p *= p;
    }
    return r;
}

/* x^e for an integer e: plain squaring of x² up to FFL_PLAIN_POWER_MAX, the
 * deficit's squaring above (see power_pair). */
static inline real power_integer(real c2, real s2, int e) {
    if (e <= FFL_PLAIN_POWER_MAX) { /* x², accurate near 1 */
        return power_of_square(select(clamp(c2, 0.0f, 1.0f), 1.0f - s2, s2 < 0.5f), e);
    }
    power_pair p; /* x² */
    p.w = clamp(s2, 0.0f, 1.0f);
    p.y = select(clamp(c2, 0.0f, 1.0f), 1.0f - p.w, p.w < 0.5f);
    power_pair r;
    r.w = (real)0.0f;
    r.y = (real)1.0f;
    if (e & 1) { /* x itself, deficit s2 / (1 + x) */
        r.y = sqrt(p.y);
        r.w = p.w / (1.0f + r.y);
        r.y = select(r.y, 1.0f - r.w, r.w < 0.5f);
    }
    for (int k = e >> 1; k != 0; k >>= 1) {
        if (k & 1) r = pair_times(r, p);
        if (k > 1) p = pair_square(p);
    }
    return r.y;
}

/* x^e for x ≥ 0 given as x² = c2 and 1 − x² = s2, with LIGHTING.md's
 * 0^0 = 1 (e is the same for every lane, in [0, 128]). */
static inline real power_of_cos2(real c2, real s2, float e) {
    if (e == 0.0f) return (real)1.0f;
    if (e == rint(e)) return power_integer(c2, s2, (int)e);
    return exp2_vector(0.5f * e * log2_cos2(c2, s2));
}

/* a·b where a zero meets an infinite factor (an unbounded attenuation, an
 * overflowed highlight): 0, never NaN. */
static inline real times(real a, real b) { return select(a * b, (real)0.0f, (a == 0.0f) | (b == 0.0f)); }

/* The highlight's per-vertex factor |n|^s_rm as mantissa · 2^exponent (it
 * can pass float's range while the highlight does not). */
typedef struct {
    real mantissa;
    mask exponent;
} scaled;

static inline scaled unscaled(real x) {
    scaled r;
    r.mantissa = x;
    r.exponent = (mask)0;
    return r;
}

#if FFL_DOUBLE
/* log2 x for x > 0, in double (once per vertex, for |n|²). */
static inline __attribute__((always_inline)) dreal log2_double(dreal x) {
    const lreal bits = AS_LONG(x);
    lreal k = ((bits >> 52) & 0x7ff) - 1023;
    dreal m = AS_DREAL((bits & 0x000fffffffffffffL) | 0x3ff0000000000000L); /* [1, 2) */
    const lreal big = m > 1.4142135623730951;
    m = big ? 0.5 * m : m;
    k = big ? k + 1 : k;
    const dreal f = m - 1.0, s = f / (2.0 + f), z = s * s;
    dreal p = fma(z, 1.0 / 19, 1.0 / 17);
    p = fma(z, p, 1.0 / 15);
    p = fma(z, p, 1.0 / 13);
    p = fma(z, p, 1.0 / 11);
    p = fma(z, p, 1.0 / 9);
    p = fma(z, p, 1.0 / 7);
    p = fma(z, p, 1.0 / 5);
    p = fma(z, p, 1.0 / 3);
    p = fma(z, p, 1.0);
    return LONG_TO_DREAL(k) + 2.8853900817779268 * s * p;
}

/* |n|^e from |n|² = len2 > 0, in double, as mantissa · 2^exponent. */
static inline __attribute__((always_inline)) scaled power_of_length(dreal len2, float e) {
    scaled r;
    if (e == rint(e)) { /* binary powers of |n|² (and |n| for odd e) */
        const int ie = (int)e;
        dreal value = (ie & 1) ? sqrt(len2) : (dreal)1.0, p = len2;
        for (int k = ie >> 1; k != 0; k >>= 1) {
            if (k & 1) value *= p;
            if (k > 1) p *= p;
        }
        const lreal bits = AS_LONG(value);
        const lreal exponent = ((bits >> 52) & 0x7ff) - 1023;
        r.mantissa = FROM_DREAL(AS_DREAL((bits & 0x000fffffffffffffL) | 0x3ff0000000000000L));
        r.exponent = DREAL_TO_INT(LONG_TO_DREAL(exponent));
        r.mantissa = select(r.mantissa, (real)0.0f, LMASK(value == 0.0));
        r.exponent = select(r.exponent, (mask)300, LMASK(isinf(value)));
    } else {
        const dreal y = fmin(fmax(0.5 * e * log2_double(len2), -300.0), 300.0);
        const dreal k = rint(y);
        r.mantissa = exp2_vector(FROM_DREAL(y - k));
        r.exponent = DREAL_TO_INT(k);
    }
    return r;
}
#endif

/* att_spot · f_i · (n ⊙ ĥ)^s_rm, as att_spot · |n|^s_rm · cos^s_rm(n, h):
 * the binary exponent of |n|^s_rm comes last, so that neither the highlight
 * nor a factor of it leaves float's range while the weight does not. */
/* Whether x^e can be taken directly from x² (see FFL_DIRECT_POWER_MAX). */
static inline int direct_power(float e) { return e == rint(e) && e <= FFL_DIRECT_POWER_MAX; }

/* What a face's |n|^s_rm needs: nothing (exponent 0 in every lane), a
 * scaling, or the exponent carried through exp2. */
typedef enum { power_unit, power_scaled, power_wide } power_range;

/* Within a factor of 4 of 1 in every lane (a near-unit normal), the binary
 * exponent is folded into the mantissa, exactly (a power of two): the
 * highlight then needs no scaling, and over- or underflows within a factor
 * of 4 of where the scaled form would. */
static inline power_range range_of(scaled* n_power) {
    if (!ANY(n_power->exponent != 0)) return power_unit;
    if (!ANY((n_power->exponent < -2) | (n_power->exponent > 2))) {
        n_power->mantissa = scale2(n_power->mantissa, n_power->exponent);
        n_power->exponent = (mask)0;
        return power_unit;
    }
    if (!ANY((n_power->exponent < -20) | (n_power->exponent > 20))) return power_scaled;
    return power_wide;
}

static inline real highlight_weight(real att_spot, scaled n_power, power_range range, real c2, real s2, float e,
                                    real n_dot_h, real n_dot_VP, const int guarded) {
    real w;
    if (e == 0.0f) { /* 0^0 = 1, and |n|^0 = 1 */
        w = att_spot;
    } else {
        const int integer = e == rint(e);
        if (integer && range != power_wide) {
            const real p =
                n_power.mantissa * (e <= FFL_DIRECT_POWER_MAX ? power_of_square(clamp(c2, 0.0f, 1.0f), (int)e)
                                                              : power_integer(c2, s2, (int)e));
            w = range == power_unit ? (guarded ? times(att_spot, p) : att_spot * p)
                                    : scale2(times(att_spot, p), n_power.exponent);
        } else {
            /* cos^e = p · 2^k, joined to |n|^e's exponent unrounded */
            const split_power c = exp2_split(0.5f * e * log2_cos2(c2, s2));
            w = scale2(times(att_spot, n_power.mantissa * c.p), c.k + n_power.exponent);
        }
        w = select(w, (real)0.0f, n_dot_h <= 0.0f); /* n ⊙ ĥ = 0 */
    }
    /* f_i; and an overflowed highlight kept finite, so that a zero light
     * color still makes it 0 (LIGHTING.md: 0 · inf is 0) */
    return select((real)0.0f, guarded ? w : fmin(w, FLT_MAX), n_dot_VP > 0.0f);
}

/* A material property for this face: the vertex color under color material,
 * else the job's constant. */
typedef struct {
    color4r emission, ambient, diffuse, specular;
} materialr;

static inline color4r broadcast(float4 v) {
    color4r c;
    c.r = (real)v.x;
    c.g = (real)v.y;
    c.b = (real)v.z;
    c.a = (real)v.w;
    return c;
}

static inline materialr face_material(__global const float4* m, int uses_color, int mode, color4r vertex_color) {
    materialr r;
    r.emission = broadcast(m[0]);
    r.ambient = broadcast(m[1]);
    r.diffuse = broadcast(m[2]);
    r.specular = broadcast(m[3]);
#if HAS(FFL_FEATURE_COLOR_MATERIAL)
    if (uses_color) {
        if (mode == FFL_CM_EMISSION) r.emission = vertex_color;
        if (mode == FFL_CM_AMBIENT || mode == FFL_CM_AMBIENT_AND_DIFFUSE) r.ambient = vertex_color;
        if (mode == FFL_CM_DIFFUSE || mode == FFL_CM_AMBIENT_AND_DIFFUSE) r.diffuse = vertex_color;
        if (mode == FFL_CM_SPECULAR) r.specular = vertex_color;
    }
#endif
    return r;
}

/* Σ weight · light color, per channel. */
typedef struct {
    real r, g, b;
} sum3;

static inline sum3 zero3(void) {
    sum3 s;
    s.r = s.g = s.b = (real)0.0f;
    return s;
}

/* Σ w · color. Where the weight can be infinite (a guarded light, an
 * overflowed highlight) a zero light color is skipped: LIGHTING.md's
 * 0 · inf contributes 0; elsewhere w · 0 is 0 anyway. */
static inline void accumulate(sum3* s, real w, float3 color, const int guarded) {
    if (guarded) {
        if (color.x != 0.0f) s->r = fma(w, color.x, s->r);
        if (color.y != 0.0f) s->g = fma(w, color.y, s->g);
        if (color.z != 0.0f) s->b = fma(w, color.z, s->b);
    } else {
        s->r = fma(w, color.x, s->r);
        s->g = fma(w, color.y, s->g);
        s->b = fma(w, color.z, s->b);
    }
}

/* Clamping (or not), and output that is never NaN: where unbounded terms of
 * both signs meet, the channel is 0. */
static inline real finish(real c, int clamp_on) {
    c = select(c, (real)0.0f, isnan(c));
    return clamp_on ? clamp(c, 0.0f, 1.0f) : c;
}

/* The color of one face: material times the summed light terms. */
static inline color4r face_color(materialr m, float4 scene_ambient, sum3 A, sum3 D, sum3 S, int with_specular,
                                 int clamp_on) {
    color4r c;
    c.r = m.emission.r + times(m.ambient.r, scene_ambient.x + A.r) + times(m.diffuse.r, D.r);
    c.g = m.emission.g + times(m.ambient.g, scene_ambient.y + A.g) + times(m.diffuse.g, D.g);
    c.b = m.emission.b + times(m.ambient.b, scene_ambient.z + A.b) + times(m.diffuse.b, D.b);
    if (with_specular) {
        c.r += times(m.specular.r, S.r);
        c.g += times(m.specular.g, S.g);
        c.b += times(m.specular.b, S.b);
    }
    c.r = finish(c.r, clamp_on);
    c.g = finish(c.g, clamp_on);
    c.b = finish(c.b, clamp_on);
    c.a = finish(m.diffuse.a, clamp_on); /* alpha: the diffuse material's */
    return c;
}

static inline color4r secondary_color(materialr m, sum3 S, int clamp_on) {
    color4r c;
    c.r = finish(times(m.specular.r, S.r), clamp_on);
    c.g = finish(times(m.specular.g, S.g), clamp_on);
    c.b = finish(times(m.specular.b, S.b), clamp_on);
    c.a = (real)0.0f;
    return c;
}

/* ---- one light ------------------------------------------------------------ */

/* What a vertex brings to every light. */
typedef struct {
    vec3r V, n, VPe; /* eye position, eye normal, unit vector to the eye (local viewer) */
    real inv_n2;     /* 1/|n|² */
    scaled n_power_front, n_power_back;
    power_range range_front, range_back;
    float shininess_front, shininess_back;
} vertex_state;

/* How light L reaches the vertex: VP_pli and att_i · spot_i. */
typedef struct {
    vec3r d, VP;
    real att_spot;
} light_reach;

/* The weights of light L's three terms (its colors multiply them). */
typedef struct {
    real ambient, diffuse, specular;  /* att·spot, att·spot·(n ⊙ VP), att·spot·f·(n ⊙ ĥ)^s_rm */
    real diffuse_back, specular_back; /* the same with −n */
} light_weights;

/* The sums of weighted light colors, per term and face. */
typedef struct {
    sum3 A, D, S, Db, Sb;
} light_sums;

/* VP_pli, att_i and spot_i. `lflags` (FFL_LIGHT_*) and `guarded` are
 * constants in specialized kernels, and the branches then vanish. */
static inline light_reach reach(__global const float4* L, const int lflags, const vertex_state* v, const int guarded) {
    light_reach r;
    const float4 P = L[FFL_L_POSITION];
    if (lflags & FFL_LIGHT_POSITIONAL) {
        r.d.x = P.x - v->V.x;
        r.d.y = P.y - v->V.y;
        r.d.z = P.z - v->V.z;
        const real d2 = dot3(r.d, r.d);
        const real inv_d = inv_length(d2); /* at the light: VP = 0 */
        r.VP.x = r.d.x * inv_d;
        r.VP.y = r.d.y * inv_d;
        r.VP.z = r.d.z * inv_d;
        r.att_spot = (real)1.0f;
#if HAS(FFL_FEATURE_ATTENUATION)
        if (lflags & FFL_LIGHT_ATTENUATED) {
            const float4 k = L[FFL_L_PARAMS];
            const real dist = d2 * inv_d; /* the unnormalized distance */
            const real denominator = fma(k.w, d2, fma(k.z, dist, k.y));
            r.att_spot = 1.0f / denominator; /* +inf where it reaches 0 (guarded lights only) */
        }
#endif
#if HAS(FFL_FEATURE_SPOT)
        if (lflags & FFL_LIGHT_SPOT) {
            /* x = P_pliV ⊙ ŝ_dli; the cone test uses the unclamped cosine,
             * the power x^e takes x² = 1 − |d × ŝ|² / (|d|²|ŝ|²). */
            const float4 spot_dir = L[FFL_L_SPOT];
            const float e = L[FFL_L_PARAMS].x;
            const real x = -dot3u(r.VP, spot_dir.xyz);
            const real c2 = x * x * L[FFL_L_SPOT_NORM].x; /* cos²: ŝ need not be exactly unit; 0 at the light */
            real power;
            if (e == rint(e) && e <= FFL_DIRECT_POWER_MAX) {
                power = power_of_square(fmin(c2, 1.0f), (int)e);
            } else {
                const real scale = (inv_d * inv_d) * L[FFL_L_SPOT_NORM].x; /* 1/(|d|²|ŝ|²) */
                const real s2 = select(cross2u(r.d, spot_dir.xyz) * scale, (real)1.0f, d2 == 0.0f);
                power = power_of_cos2(c2, s2, e);
            }
            const real spot = select((real)0.0f, power, x >= spot_dir.w);
            r.att_spot = guarded ? times(r.att_spot, spot) : r.att_spot * spot;
        }
#endif
    } else {
        /* directional: VP is the light's direction, no attenuation, and the
         * spot factor is the same for every vertex. */
        r.VP.x = (real)P.x;
        r.VP.y = (real)P.y;
        r.VP.z = (real)P.z;
        r.att_spot = (real)L[FFL_L_AMBIENT].w;
    }
    return r;
}

/* The ambient, diffuse and specular weights of a light that reaches the vertex. */
static inline light_weights shade(__global const float4* L, const int lflags, light_reach r, const vertex_state* v,
                                  const int two_side, const int local_viewer, const int guarded) {
    light_weights w;
    w.ambient = r.att_spot;
    const real n_dot_VP = dot3(v->n, r.VP);
    w.diffuse = guarded ? times(r.att_spot, fmax(n_dot_VP, 0.0f)) : r.att_spot * fmax(n_dot_VP, 0.0f);
    w.diffuse_back = guarded ? times(r.att_spot, fmax(-n_dot_VP, 0.0f)) : r.att_spot * fmax(-n_dot_VP, 0.0f);
    w.specular = w.specular_back = (real)0.0f;
    if (lflags & FFL_LIGHT_SPECULAR) {
        /* n ⊙ ĥ with ĥ = h/|h|, h = VP_pli + VP_e (or + (0,0,1)); its
         * square (n·ĥ)² = |n|²(1 − |n × h|²/(|n|²|h|²)). */
        /* sin²(n, h) from a cross product, only for the exponents that need it */
        const int need_sin2 = !(direct_power(v->shininess_front) && v->range_front != power_wide) ||
                              (two_side && !(direct_power(v->shininess_back) && v->range_back != power_wide));
        real n_dot_h, scale, sin2 = (real)0.0f;
        if (!local_viewer && !(lflags & FFL_LIGHT_POSITIONAL)) {
            const float4 h_hat = L[FFL_L_HALFWAY];
            n_dot_h = dot3u(v->n, h_hat.xyz);
            scale = v->inv_n2 * h_hat.w; /* 1/(|n|²|ĥ|²) */
            if (need_sin2) sin2 = cross2u(v->n, h_hat.xyz) * scale;
        } else {
            vec3r h;
            h.x = r.VP.x + v->VPe.x;
            h.y = r.VP.y + v->VPe.y;
            h.z = r.VP.z + v->VPe.z;
            n_dot_h = dot3(v->n, h); /* |h| = 0: ĥ = 0, n ⊙ ĥ = 0 */
            scale = v->inv_n2 / dot3(h, h);
            if (need_sin2) sin2 = cross2(v->n, h) * scale;
        }
        const real c2 = n_dot_h * n_dot_h * scale; /* cos²(n, h) */
        /* f_i: no highlight where n · VP <= 0; n ⊙ ĥ = 0 where n · h <= 0. */
        w.specular = highlight_weight(r.att_spot, v->n_power_front, v->range_front, c2, sin2, v->shininess_front,
                                      n_dot_h, n_dot_VP, guarded);
        if (two_side) { /* the back face: −n, the same angle */
            w.specular_back = highlight_weight(r.att_spot, v->n_power_back, v->range_back, c2, sin2, v->shininess_back,
                                               -n_dot_h, -n_dot_VP, guarded);
        }
    }
    return w;
}

static inline void add_light(light_sums* s, light_weights w, __global const float4* L, const int two_side,
                             const int guarded) {
    accumulate(&s->A, w.ambient, L[FFL_L_AMBIENT].xyz, guarded);
    accumulate(&s->D, w.diffuse, L[FFL_L_DIFFUSE].xyz, guarded);
    accumulate(&s->S, w.specular, L[FFL_L_SPECULAR].xyz, guarded);
    if (two_side) {
        accumulate(&s->Db, w.diffuse_back, L[FFL_L_DIFFUSE].xyz, guarded);
        accumulate(&s->Sb, w.specular_back, L[FFL_L_SPECULAR].xyz, guarded);
    }
}

/* Lights [begin, end): the sums of their weighted colors. */
static inline void light_loop(light_sums* s, __global const float4* lights, int begin, int end, const vertex_state* v,
                              const int two_side, const int local_viewer) {
    for (int i = begin; i < end; ++i) {
        __global const float4* L = lights + i * FFL_LIGHT_FLOAT4S;
        const int lflags = as_int(L[FFL_L_POSITION].w);
        const int guarded = HAS(FFL_FEATURE_UNBOUNDED) && (lflags & FFL_LIGHT_UNBOUNDED);
        const light_reach r = reach(L, lflags, v, guarded);
        add_light(s, shade(L, lflags, r, v, two_side, local_viewer, guarded), L, two_side, guarded);
    }
}

/* ---- the vertex in eye coordinates --------------------------------------- */

/* V = V_e = M · V_object, and VP_e, the unit vector from the vertex to the
 * eye, for the local viewer ((0, 0, 1) otherwise). */
static inline void eye_position(vertex_state* v, __global const float4* J, vec3r Vo, const int local_viewer) {
    const float4 m0 = J[FFL_J_MODELVIEW], m1 = J[FFL_J_MODELVIEW + 1], m2 = J[FFL_J_MODELVIEW + 2];
    vec3r V;
    vec3r VPe;
    VPe.x = VPe.y = (real)0.0f;
    VPe.z = (real)1.0f;
#if FFL_DOUBLE
    {
        /* Per vertex in double: V rounded once, and VP_e from it. */
        const dreal x = TO_DREAL(Vo.x), y = TO_DREAL(Vo.y), z = TO_DREAL(Vo.z);
#if HAS(FFL_FEATURE_MODELVIEW)
        const double4 r0 = convert_double4(m0), r1 = convert_double4(m1), r2 = convert_double4(m2);
        const dreal vx = fma(r0.x, x, fma(r0.y, y, fma(r0.z, z, r0.w)));
        const dreal vy = fma(r1.x, x, fma(r1.y, y, fma(r1.z, z, r1.w)));
        const dreal vz = fma(r2.x, x, fma(r2.y, y, fma(r2.z, z, r2.w)));
        V.x = FROM_DREAL(vx);
        V.y = FROM_DREAL(vy);
        V.z = FROM_DREAL(vz);
#else
        const dreal vx = x, vy = y, vz = z; /* the identity: V = V_object */
        V = Vo;
#endif
#if HAS(FFL_FEATURE_LOCAL_VIEWER)
        if (local_viewer) {
            const dreal len2 = fma(vx, vx, fma(vy, vy, vz * vz));
            const dreal inv = len2 > 0.0 ? -1.0 / sqrt(len2) : (dreal)0.0;
            VPe.x = FROM_DREAL(vx * inv);
            VPe.y = FROM_DREAL(vy * inv);
            VPe.z = FROM_DREAL(vz * inv);
        }
#endif
    }
#else
#if HAS(FFL_FEATURE_MODELVIEW)
    V.x = fma(m0.x, Vo.x, fma(m0.y, Vo.y, fma(m0.z, Vo.z, m0.w)));
    V.y = fma(m1.x, Vo.x, fma(m1.y, Vo.y, fma(m1.z, Vo.z, m1.w)));
    V.z = fma(m2.x, Vo.x, fma(m2.y, Vo.y, fma(m2.z, Vo.z, m2.w)));
#else
    V = Vo; /* the identity */
#endif
#if HAS(FFL_FEATURE_LOCAL_VIEWER)
    if (local_viewer) {
        const real inv = inv_length(dot3(V, V));
        VPe.x = -V.x * inv;
        VPe.y = -V.y * inv;
        VPe.z = -V.z * inv;
    }
#endif
#endif
    v->V = V;
    v->VPe = VPe;
}

/* n = n_e = n_object · M⁻¹, normalized only when asked (a zero normal stays
 * zero), and |n|^s_rm of each face for the highlight. The normal is
 * transformed in double: without normalize, the highlight's power raises
 * |n| to s_rm, up to 128, which would amplify float32's rounding of n and
 * |n|² beyond the tolerance. */
static inline void eye_normal(vertex_state* v, __global const float4* J, vec3r no, const int flags) {
    const float shininess_front = v->shininess_front, shininess_back = v->shininess_back;
    vec3r n;
    scaled n_power_front, n_power_back;
#if FFL_DOUBLE
    {
        const dreal x = TO_DREAL(no.x), y = TO_DREAL(no.y), z = TO_DREAL(no.z);
#if HAS(FFL_FEATURE_MODELVIEW)
        const double4 q0 = convert_double4(J[FFL_J_NORMAL]) + convert_double4(J[FFL_J_NORMAL_LO]);
        const double4 q1 = convert_double4(J[FFL_J_NORMAL + 1]) + convert_double4(J[FFL_J_NORMAL_LO + 1]);
        const double4 q2 = convert_double4(J[FFL_J_NORMAL + 2]) + convert_double4(J[FFL_J_NORMAL_LO + 2]);
        dreal nx = fma(q0.x, x, fma(q0.y, y, q0.z * z));
        dreal ny = fma(q1.x, x, fma(q1.y, y, q1.z * z));
        dreal nz = fma(q2.x, x, fma(q2.y, y, q2.z * z));
#else
        dreal nx = x, ny = y, nz = z; /* the identity's inverse transpose is the identity */
#endif
        const dreal len2 = fma(nx, nx, fma(ny, ny, nz * nz));
        if (flags & FFL_JOB_NORMALIZE) {
            const dreal inv = len2 > 0.0 ? 1.0 / sqrt(len2) : (dreal)0.0; /* a zero normal stays zero */
            nx *= inv;
            ny *= inv;
            nz *= inv;
            n_power_front = n_power_back = unscaled((real)1.0f); /* exactly unit (a zero normal has no highlight) */
        } else {
            const dreal safe = len2 > 0.0 ? len2 : (dreal)1.0; /* a zero normal has no highlight */
            n_power_front = power_of_length(safe, shininess_front);
            n_power_back = power_of_length(safe, shininess_back);
        }
        n.x = FROM_DREAL(nx);
        n.y = FROM_DREAL(ny);
        n.z = FROM_DREAL(nz);
    }
#else
    {
#if HAS(FFL_FEATURE_MODELVIEW)
        const float4 q0 = J[FFL_J_NORMAL], q1 = J[FFL_J_NORMAL + 1], q2 = J[FFL_J_NORMAL + 2];
        n.x = dot3u(no, q0.xyz);
        n.y = dot3u(no, q1.xyz);
        n.z = dot3u(no, q2.xyz);
#else
        n = no;
#endif
        const real len2 = dot3(n, n);
        if (flags & FFL_JOB_NORMALIZE) {
            const real inv = inv_length(len2);
            n.x *= inv;
            n.y *= inv;
            n.z *= inv;
            n_power_front = n_power_back = unscaled((real)1.0f);
        } else {
            const real lg_n2 = log2_deficit(len2, 1.0f - len2);
            n_power_front =
                unscaled(shininess_front == 0.0f ? (real)1.0f : exp2_vector(0.5f * shininess_front * lg_n2));
            n_power_back = unscaled(shininess_back == 0.0f ? (real)1.0f : exp2_vector(0.5f * shininess_back * lg_n2));
        }
    }
#endif
    v->n = n;
    v->n_power_front = n_power_front;
    v->n_power_back = n_power_back;
}

/* What every light of the job sees of this vertex: V, VP_e, n, |n|^s_rm. */
static inline vertex_state vertex_of(__global const float4* J, vec3r Vo, vec3r no, const int flags, const int two_side,
                                     const int local_viewer) {
    vertex_state v;
    v.shininess_front = J[FFL_J_SHININESS].x;
    v.shininess_back = J[FFL_J_SHININESS].y;
    eye_position(&v, J, Vo, local_viewer);
    eye_normal(&v, J, no, flags);
    v.inv_n2 = 1.0f / dot3(v.n, v.n);
    v.range_front = range_of(&v.n_power_front);
    v.range_back = two_side ? range_of(&v.n_power_back) : power_unit;
    return v;
}

/* ---- the colors ------------------------------------------------------------ */

/* c = e_cm + a_cm·(a_cs + A) + d_cm·D (+ s_cm·S) of each face that exists,
 * with the material's properties replaced by the vertex color under color
 * material; the secondary colors s_cm·S apart under separate specular. */
static inline void store_colors(const light_sums* s, __global const float4* J, const int flags, const int cm_mode,
                                __global const float* colors, int chunk, const int two_side, const int separate,
                                __global out_t* front, __global out_t* back, __global out_t* front_secondary,
                                __global out_t* back_secondary) {
    color4r vertex_color;
#if HAS(FFL_FEATURE_COLOR_MATERIAL)
    if (flags & (FFL_JOB_CM_FRONT | FFL_JOB_CM_BACK))
        vertex_color = load_rgba(colors, chunk);
    else
#endif
        vertex_color = broadcast((float4)(1.0f));

    const int clamp_on = flags & FFL_JOB_CLAMP;
    const float4 scene_ambient = J[FFL_J_SCENE_AMBIENT];
    const materialr mf = face_material(J + FFL_J_FRONT, flags & FFL_JOB_CM_FRONT, cm_mode, vertex_color);
    store_rgba(front, chunk, face_color(mf, scene_ambient, s->A, s->D, s->S, !separate, clamp_on));
#if HAS(FFL_FEATURE_SEPARATE_SPECULAR)
    if (separate) store_rgba(front_secondary, chunk, secondary_color(mf, s->S, clamp_on));
#endif
#if HAS(FFL_FEATURE_TWO_SIDE)
    if (two_side) {
        const materialr mb = face_material(J + FFL_J_BACK, flags & FFL_JOB_CM_BACK, cm_mode, vertex_color);
        store_rgba(back, chunk, face_color(mb, scene_ambient, s->A, s->Db, s->Sb, !separate, clamp_on));
#if HAS(FFL_FEATURE_SEPARATE_SPECULAR)
        if (separate) store_rgba(back_secondary, chunk, secondary_color(mb, s->Sb, clamp_on));
#endif
    }
#endif
}

/* ---- the kernel ---------------------------------------------------------- */

/* chunk_jobs[c] is the job (index into `jobs`) of vertices [c·W, c·W + W), or
 * -1 for padding. Vertex data and outputs of all jobs of a batch are
 * concatenated, each job starting on a chunk boundary. The parameters are in
 * layout.h's FFL_ARG_* order, by which the host binds them. */
__kernel void light_vertices(__global const float* positions, __global const float* normals,
                             __global const float* colors, __global const int* chunk_jobs, __global const float4* jobs,
                             __global const float4* lights, __global out_t* front, __global out_t* back,
                             __global out_t* front_secondary, __global out_t* back_secondary, const int chunk_count) {
    const int chunk = (int)get_global_id(0);
    if (chunk >= chunk_count) return;
    const int job = chunk_jobs[chunk];
    if (job < 0) return;

    __global const float4* J = jobs + job * FFL_JOB_FLOAT4S;
    const int4 control = as_int4(J[FFL_J_CONTROL]);
    const int flags = control.x;
    const int two_side = HAS(FFL_FEATURE_TWO_SIDE) && (flags & FFL_JOB_TWO_SIDE);
    const int separate = HAS(FFL_FEATURE_SEPARATE_SPECULAR) && (flags & FFL_JOB_SEPARATE_SPECULAR);
    const int local_viewer = HAS(FFL_FEATURE_LOCAL_VIEWER) && (flags & FFL_JOB_LOCAL_VIEWER);

    const vertex_state v =
        vertex_of(J, load_xyz(positions, chunk), load_xyz(normals, chunk), flags, two_side, local_viewer);

    /* Σ_i over the job's lights: the weighted light colors of each term. */
    light_sums sums;
    sums.A = sums.D = sums.S = sums.Db = sums.Sb = zero3();
    const int first = control.y, count = control.z;
    light_loop(&sums, lights, first, first + count, &v, two_side, local_viewer);

    store_colors(&sums, J, flags, control.w, colors, chunk, two_side, separate, front, back, front_secondary,
                 back_secondary);
}
