/* OpenGL's fixed-function per-vertex lighting (../shared/LIGHTING.md), in
 * OpenCL C. The program is layout.h (the job and light records the host
 * packs), vectors.cl (the vector types, packed access, dot products),
 * powers.cl (accurate powers), then this file: the equation.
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
 * bits; a feature off is compiled out), FFL_UNORM8 (0: float32 colors, 1: 8-bit),
 * and where every record of a launch shares them, FFL_SPOT_EXPONENT,
 * FFL_SHININESS_FRONT, FFL_SHININESS_BACK (integers: the powers then unroll).
 */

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
#ifdef FFL_SPOT_EXPONENT
            const float e = (float)FFL_SPOT_EXPONENT; /* every positional spotlight of the launch has it */
#else
            const float e = L[FFL_L_PARAMS].x;
#endif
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

/* The ambient, diffuse and specular weights of a light that reaches the
 * vertex; n_dot_VP = n · VP_pli. */
static inline light_weights shade(__global const float4* L, const int lflags, light_reach r, real n_dot_VP,
                                  const vertex_state* v, const int two_side, const int local_viewer,
                                  const int guarded) {
    light_weights w;
    w.ambient = r.att_spot;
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

/* Lights [begin, end): the sums of their weighted colors.
 *
 * Two exact shortcuts for a whole vector of vertices (real meshes are
 * spatially coherent, so neighbours mostly agree): where att_i·spot_i is 0 in
 * every lane (outside a spotlight's cone), every weight of the light is 0
 * (times() makes an unbounded attenuation's 0·inf 0 too), and the light is
 * skipped; where one-sided and n ⊙ VP_pli ≤ 0 in every lane (facing away),
 * the diffuse and specular weights are 0 (f_i = 0) and only the ambient term
 * is added. Adding a 0 weight leaves a sum unchanged, so the colors are the
 * same bits with or without the shortcuts. */
static inline void light_loop(light_sums* s, __global const float4* lights, int begin, int end, const vertex_state* v,
                              const int two_side, const int local_viewer) {
    for (int i = begin; i < end; ++i) {
        __global const float4* L = lights + i * FFL_LIGHT_FLOAT4S;
        const int lflags = as_int(L[FFL_L_POSITION].w);
        const int guarded = HAS(FFL_FEATURE_UNBOUNDED) && (lflags & FFL_LIGHT_UNBOUNDED);
        const light_reach r = reach(L, lflags, v, guarded);
        if (!ANY(r.att_spot != 0.0f)) continue; /* no lane is reached */
        const real n_dot_VP = dot3(v->n, r.VP);
        if (!two_side && !ANY(n_dot_VP > 0.0f)) { /* every lane faces away: a_cli only */
            accumulate(&s->A, r.att_spot, L[FFL_L_AMBIENT].xyz, guarded);
            continue;
        }
        add_light(s, shade(L, lflags, r, n_dot_VP, v, two_side, local_viewer, guarded), L, two_side, guarded);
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
    /* s_rm, a constant where every record of the launch has the same */
#ifdef FFL_SHININESS_FRONT
    v.shininess_front = (float)FFL_SHININESS_FRONT;
#else
    v.shininess_front = J[FFL_J_SHININESS].x;
#endif
#ifdef FFL_SHININESS_BACK
    v.shininess_back = (float)FFL_SHININESS_BACK;
#else
    v.shininess_back = J[FFL_J_SHININESS].y;
#endif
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
