/* The vector types lighting.cl computes in, and the packed xyz / rgba
 * access of its inputs and outputs: each work-item lights FFL_WIDTH
 * consecutive vertices as one vector ("real" is floatN). Comes after
 * layout.h and before powers.cl and lighting.cl in the program
 * (kernels/CMakeLists.txt). Also the build options' defaults.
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

/* any(lane): vector comparisons give -1 per true lane, scalar ones give 1.
 * Clang's reduction compiles to a mask test (vcmpps + kortestw on AVX-512);
 * PoCL's any() takes the lanes one by one. */
#if FFL_WIDTH == 1
#define ANY(m) (m)
#elif defined(__has_builtin) && __has_builtin(__builtin_reduce_or)
#define ANY(m) (__builtin_reduce_or(m) != 0)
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

/* 1/√x. PoCL compiles rsqrt() as a square root and a division, the two
 * slowest instructions there are; on AVX-512, the 14-bit estimate
 * vrsqrt14ps and one Newton step give it to about 1 ulp instead (the
 * tests' worst differences unchanged), for 1.1-1.2x the kernel's speed. */
#if FFL_WIDTH == 16 && defined(__AVX512F__) && __has_builtin(__builtin_ia32_rsqrt14ps512_mask)
typedef float v16sf __attribute__((vector_size(64)));
static inline real rsqrt_fast(real x) {
    const v16sf a = __builtin_astype(x, v16sf), none = __builtin_astype((real)0.0f, v16sf);
    const real y = __builtin_astype(__builtin_ia32_rsqrt14ps512_mask(a, none, (ushort)0xffff), real);
    return select(y * fma(-0.5f * x * y, y, 1.5f), y, y == 0.0f); /* rsqrt(inf) = 0 */
}
#else
#define rsqrt_fast rsqrt
#endif

/* 1/|v|, and 0 for a zero-length v: normalizing a zero vector gives zero. */
static inline real inv_length(real len2) { return select((real)0.0f, rsqrt_fast(len2), len2 > 0.0f); }
