/* Powers x^e for the highlight and the spot factor, kept accurate where x is
 * near 1 (LIGHTING.md's (n⊙ĥ)^s_rm and (−VP⊙ŝ)^s_rl): after vectors.cl, before
 * lighting.cl in the program. */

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
