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

#if FFL_WIDTH == 16
typedef float16 real;
typedef int16 mask;
typedef uchar16 ureal;
#define CONVERT_UNORM(x) convert_uchar16_sat_rte(x)
#elif FFL_WIDTH == 8
typedef float8 real;
typedef int8 mask;
typedef uchar8 ureal;
#define CONVERT_UNORM(x) convert_uchar8_sat_rte(x)
#elif FFL_WIDTH == 4
typedef float4 real;
typedef int4 mask;
typedef uchar4 ureal;
#define CONVERT_UNORM(x) convert_uchar4_sat_rte(x)
#elif FFL_WIDTH == 1
typedef float real;
typedef int mask;
typedef uchar ureal;
#define CONVERT_UNORM(x) convert_uchar_sat_rte(x)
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
    v.x = (float16)(a.s0, a.s3, a.s6, a.s9, a.sc, a.sf, b.s2, b.s5,
                    b.s8, b.sb, b.se, c.s1, c.s4, c.s7, c.sa, c.sd);
    v.y = (float16)(a.s1, a.s4, a.s7, a.sa, a.sd, b.s0, b.s3, b.s6,
                    b.s9, b.sc, b.sf, c.s2, c.s5, c.s8, c.sb, c.se);
    v.z = (float16)(a.s2, a.s5, a.s8, a.sb, a.se, b.s1, b.s4, b.s7,
                    b.sa, b.sd, c.s0, c.s3, c.s6, c.s9, c.sc, c.sf);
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

/* 1/|v|, and 0 for a zero-length v: normalizing a zero vector gives zero. */
static inline real inv_length(real len2) { return select((real)0.0f, rsqrt(len2), len2 > 0.0f); }

/* x^e for x >= 0 with LIGHTING.md's rule 0^0 = 1 (e is the same for every lane). */
static inline real power(real x, float e) {
    if (e == 0.0f) return (real)1.0f;
    return select((real)0.0f, exp2(e * log2(x)), x > 0.0f);
}

/* a·b where an unbounded attenuation (+inf) meets a zero: 0, never NaN. */
static inline real times(real a, real b) { return select(a * b, (real)0.0f, (a == 0.0f) | (b == 0.0f)); }
static inline real times_u(real a, float b) { return b == 0.0f ? (real)0.0f : select(a * b, (real)0.0f, a == 0.0f); }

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

static inline void accumulate(sum3* s, real w, float3 color, int guarded) {
    if (guarded) {
        s->r += times_u(w, color.x);
        s->g += times_u(w, color.y);
        s->b += times_u(w, color.z);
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
static inline color4r face_color(materialr m, float4 scene_ambient, sum3 A, sum3 D, sum3 S,
                                 int with_specular, int clamp_on) {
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

/* ---- the kernel ---------------------------------------------------------- */

/* chunk_jobs[c] is the job (index into `jobs`) of vertices [c·W, c·W + W), or
 * -1 for padding. Vertex data and outputs of all jobs of a batch are
 * concatenated, each job starting on a chunk boundary. */
__kernel void light_vertices(__global const float* positions, __global const float* normals,
                             __global const float* colors, __global const int* chunk_jobs,
                             __global const float4* jobs, __global const float4* lights,
                             __global out_t* front, __global out_t* back,
                             __global out_t* front_secondary, __global out_t* back_secondary,
                             const int chunk_count) {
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

    /* Eye coordinates: V = M · V_object; n = n_object · M⁻¹ (normalized only
     * when asked; a zero normal stays zero). */
    const vec3r Vo = load_xyz(positions, chunk);
    const vec3r no = load_xyz(normals, chunk);
    const float4 m0 = J[FFL_J_MODELVIEW], m1 = J[FFL_J_MODELVIEW + 1], m2 = J[FFL_J_MODELVIEW + 2];
    vec3r V;
    V.x = fma(m0.x, Vo.x, fma(m0.y, Vo.y, fma(m0.z, Vo.z, m0.w)));
    V.y = fma(m1.x, Vo.x, fma(m1.y, Vo.y, fma(m1.z, Vo.z, m1.w)));
    V.z = fma(m2.x, Vo.x, fma(m2.y, Vo.y, fma(m2.z, Vo.z, m2.w)));
    const float4 q0 = J[FFL_J_NORMAL], q1 = J[FFL_J_NORMAL + 1], q2 = J[FFL_J_NORMAL + 2];
    vec3r n;
    n.x = dot3u(no, q0.xyz);
    n.y = dot3u(no, q1.xyz);
    n.z = dot3u(no, q2.xyz);
    if (flags & FFL_JOB_NORMALIZE) {
        const real inv = inv_length(dot3(n, n));
        n.x *= inv;
        n.y *= inv;
        n.z *= inv;
    }

    /* VP_e for the local viewer: unit vector from the vertex to the eye. */
    vec3r VPe;
    VPe.x = VPe.y = (real)0.0f;
    VPe.z = (real)1.0f;
#if HAS(FFL_FEATURE_LOCAL_VIEWER)
    if (local_viewer) {
        const real inv = inv_length(dot3(V, V));
        VPe.x = -V.x * inv;
        VPe.y = -V.y * inv;
        VPe.z = -V.z * inv;
    }
#endif

    const float shininess_front = J[FFL_J_SHININESS].x;
    const float shininess_back = J[FFL_J_SHININESS].y;

    sum3 A = zero3();              /* Σ att·spot·a_cli */
    sum3 D = zero3(), S = zero3();  /* front: Σ att·spot·(n⊙VP)·d_cli, Σ att·spot·f·(n⊙ĥ)^s_rm·s_cli */
    sum3 Db = zero3(), Sb = zero3(); /* back, with −n */

    const int first = control.y, count = control.z;
    for (int i = 0; i < count; ++i) {
        __global const float4* L = lights + (first + i) * FFL_LIGHT_FLOAT4S;
        const float4 P = L[FFL_L_POSITION];
        const int lflags = as_int(P.w);
        const int guarded = HAS(FFL_FEATURE_UNBOUNDED) && (lflags & FFL_LIGHT_UNBOUNDED);

        /* VP_pli, att_i and spot_i */
        vec3r VP;
        real att_spot;
        if (lflags & FFL_LIGHT_POSITIONAL) {
            vec3r d;
            d.x = P.x - V.x;
            d.y = P.y - V.y;
            d.z = P.z - V.z;
            const real d2 = dot3(d, d);
            const real inv_d = inv_length(d2); /* at the light: VP = 0 */
            VP.x = d.x * inv_d;
            VP.y = d.y * inv_d;
            VP.z = d.z * inv_d;
            att_spot = (real)1.0f;
#if HAS(FFL_FEATURE_ATTENUATION)
            if (lflags & FFL_LIGHT_ATTENUATED) {
                const float4 k = L[FFL_L_PARAMS];
                const real dist = d2 * inv_d; /* the unnormalized distance */
                const real denominator = fma(k.w, d2, fma(k.z, dist, k.y));
                att_spot = 1.0f / denominator; /* +inf where it reaches 0 (guarded lights only) */
            }
#endif
#if HAS(FFL_FEATURE_SPOT)
            if (lflags & FFL_LIGHT_SPOT) {
                /* x = P_pliV ⊙ ŝ_dli; the cone test uses the unclamped cosine. */
                const float4 spot_dir = L[FFL_L_SPOT];
                const real x = -dot3u(VP, spot_dir.xyz);
                const real spot = select((real)0.0f, power(fmax(x, 0.0f), L[FFL_L_PARAMS].x), x >= spot_dir.w);
                att_spot = guarded ? times(att_spot, spot) : att_spot * spot;
            }
#endif
        } else {
            /* directional: VP is the light's direction, no attenuation, and the
             * spot factor is the same for every vertex. */
            VP.x = (real)P.x;
            VP.y = (real)P.y;
            VP.z = (real)P.z;
            att_spot = (real)L[FFL_L_AMBIENT].w;
        }
        if (!ANY(att_spot != 0.0f)) continue; /* outside every lane's cone */

        accumulate(&A, att_spot, L[FFL_L_AMBIENT].xyz, guarded);

        const real n_dot_VP = dot3(n, VP);
        accumulate(&D, guarded ? times(att_spot, fmax(n_dot_VP, 0.0f)) : att_spot * fmax(n_dot_VP, 0.0f),
                   L[FFL_L_DIFFUSE].xyz, guarded);
#if HAS(FFL_FEATURE_TWO_SIDE)
        if (two_side) {
            accumulate(&Db, guarded ? times(att_spot, fmax(-n_dot_VP, 0.0f)) : att_spot * fmax(-n_dot_VP, 0.0f),
                       L[FFL_L_DIFFUSE].xyz, guarded);
        }
#endif

        if (lflags & FFL_LIGHT_SPECULAR) {
            /* n ⊙ ĥ with ĥ = h/|h|, h = VP_pli + VP_e (or + (0,0,1)). */
            real n_dot_h;
            if (!local_viewer && !(lflags & FFL_LIGHT_POSITIONAL)) {
                n_dot_h = dot3u(n, L[FFL_L_HALFWAY].xyz);
            } else {
                vec3r h;
                h.x = VP.x + VPe.x;
                h.y = VP.y + VPe.y;
                h.z = VP.z + VPe.z;
                n_dot_h = dot3(n, h) * inv_length(dot3(h, h)); /* |h| = 0: ĥ = 0 */
            }
            /* f_i: no highlight where n · VP <= 0 */
            const real highlight = select((real)0.0f, power(fmax(n_dot_h, 0.0f), shininess_front), n_dot_VP > 0.0f);
            accumulate(&S, guarded ? times(att_spot, highlight) : att_spot * highlight, L[FFL_L_SPECULAR].xyz, guarded);
#if HAS(FFL_FEATURE_TWO_SIDE)
            if (two_side) {
                const real highlight_b = select((real)0.0f, power(fmax(-n_dot_h, 0.0f), shininess_back), n_dot_VP < 0.0f);
                accumulate(&Sb, guarded ? times(att_spot, highlight_b) : att_spot * highlight_b,
                           L[FFL_L_SPECULAR].xyz, guarded);
            }
#endif
        }
    }

    /* Materials (color material replaces a property by the vertex color). */
    const int cm_mode = control.w;
    color4r vertex_color;
#if HAS(FFL_FEATURE_COLOR_MATERIAL)
    if (flags & (FFL_JOB_CM_FRONT | FFL_JOB_CM_BACK)) vertex_color = load_rgba(colors, chunk);
    else
#endif
        vertex_color = broadcast((float4)(1.0f));

    const int clamp_on = flags & FFL_JOB_CLAMP;
    const float4 scene_ambient = J[FFL_J_SCENE_AMBIENT];
    const materialr mf = face_material(J + FFL_J_FRONT, flags & FFL_JOB_CM_FRONT, cm_mode, vertex_color);
    store_rgba(front, chunk, face_color(mf, scene_ambient, A, D, S, !separate, clamp_on));
#if HAS(FFL_FEATURE_SEPARATE_SPECULAR)
    if (separate) store_rgba(front_secondary, chunk, secondary_color(mf, S, clamp_on));
#endif
#if HAS(FFL_FEATURE_TWO_SIDE)
    if (two_side) {
        const materialr mb = face_material(J + FFL_J_BACK, flags & FFL_JOB_CM_BACK, cm_mode, vertex_color);
        store_rgba(back, chunk, face_color(mb, scene_ambient, A, Db, Sb, !separate, clamp_on));
#if HAS(FFL_FEATURE_SEPARATE_SPECULAR)
        if (separate) store_rgba(back_secondary, chunk, secondary_color(mb, Sb, clamp_on));
#endif
    }
#endif
}
