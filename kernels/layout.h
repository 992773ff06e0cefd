/* The records the host packs and lighting.cl reads: one source of truth for
 * both sides (this file is compiled as C++ by the host and prepended to the
 * OpenCL program). Records are arrays of float4; integers travel as the bits
 * of a float (as_int in the kernel, std::bit_cast on the host). */
#ifndef FFLIGHT_KERNEL_LAYOUT_H
#define FFLIGHT_KERNEL_LAYOUT_H

/* One light, 8 float4s. */
#define FFL_LIGHT_FLOAT4S 8
/* FFL_L_POSITION, xyz: eye position P/w (positional) or VP = normalize(P.xyz)
 * (directional); w: flags (FFL_LIGHT_*) */
#define FFL_L_POSITION 0
#define FFL_L_SPOT 1      /* xyz: spot direction ŝ (normalized); w: cos(cutoff) */
#define FFL_L_PARAMS 2    /* x: spot exponent; y, z, w: k0, k1, k2 */
#define FFL_L_AMBIENT 3   /* xyz: a_cli; w: spot factor of a directional light */
#define FFL_L_DIFFUSE 4   /* xyz: d_cli */
#define FFL_L_SPECULAR 5  /* xyz: s_cli */
#define FFL_L_HALFWAY 6   /* xyz: ĥ of a directional light for the infinite viewer; w: 1/|ĥ|² (0 for ĥ = 0) */
#define FFL_L_SPOT_NORM 7 /* x: 1/|ŝ|² of the float ŝ */

#define FFL_LIGHT_POSITIONAL 1 /* P.w != 0 */
#define FFL_LIGHT_SPOT 2       /* cutoff != 180 */
#define FFL_LIGHT_ATTENUATED 4 /* positional and (k0,k1,k2) != (1,0,0) */
#define FFL_LIGHT_UNBOUNDED 8  /* k0 so small that 1/denominator may overflow */
#define FFL_LIGHT_SPECULAR 16  /* s_cli.rgb != 0: the highlight can contribute */

/* One job of a batch, 20 float4s. */
#define FFL_JOB_FLOAT4S 20
#define FFL_J_MODELVIEW 0 /* 3 rows of M (affine), divided by M's w */
#define FFL_J_NORMAL 3    /* 3 rows of the normal matrix, rescale folded in */
#define FFL_J_SCENE_AMBIENT 6
#define FFL_J_FRONT 7      /* emission, ambient, diffuse, specular */
#define FFL_J_BACK 11      /* emission, ambient, diffuse, specular */
#define FFL_J_SHININESS 15 /* x: front s_rm, y: back s_rm */
/* FFL_J_CONTROL, x: flags (FFL_JOB_*), y: first light, z: light count,
 * w: color material mode (FFL_CM_*) */
#define FFL_J_CONTROL 16
/* FFL_J_NORMAL_LO, 3 rows: the normal matrix's rounding error (hi + lo =
 * the double matrix), for the per-vertex normal in double */
#define FFL_J_NORMAL_LO 17

#define FFL_JOB_TWO_SIDE 1
#define FFL_JOB_SEPARATE_SPECULAR 2
#define FFL_JOB_LOCAL_VIEWER 4
#define FFL_JOB_NORMALIZE 8
#define FFL_JOB_CLAMP 16
#define FFL_JOB_CM_FRONT 32 /* color material applies to the front material */
#define FFL_JOB_CM_BACK 64  /* ... and/or the back one */

#define FFL_CM_EMISSION 0
#define FFL_CM_AMBIENT 1
#define FFL_CM_DIFFUSE 2
#define FFL_CM_SPECULAR 3
#define FFL_CM_AMBIENT_AND_DIFFUSE 4

/* The parameters of light_vertices, by index: the kernel declares them in
 * this order and the host binds them by these names (kernel_arguments). */
#define FFL_ARG_POSITIONS 0    /* xyz per vertex */
#define FFL_ARG_NORMALS 1      /* xyz per vertex */
#define FFL_ARG_COLORS 2       /* rgba per vertex (color material) */
#define FFL_ARG_CHUNK_JOBS 3   /* the job of each chunk of FFL_WIDTH vertices */
#define FFL_ARG_JOBS 4         /* FFL_JOB_FLOAT4S per job */
#define FFL_ARG_LIGHTS 5       /* FFL_LIGHT_FLOAT4S per light */
#define FFL_ARG_FRONT 6        /* the outputs: front, back, front_secondary, */
#define FFL_ARG_OUTPUTS 4      /* back_secondary, from FFL_ARG_FRONT on */
#define FFL_ARG_BUFFERS 10     /* the buffer parameters, 0 to 9 */
#define FFL_ARG_CHUNK_COUNT 10 /* int: chunks in the launch */
#define FFL_ARG_COUNT 11

/* Compile-time switches (-D) of a kernel variant; a variant with a feature
 * off must never see a job that uses it. */
#define FFL_FEATURE_TWO_SIDE 1
#define FFL_FEATURE_SEPARATE_SPECULAR 2
#define FFL_FEATURE_LOCAL_VIEWER 4
#define FFL_FEATURE_COLOR_MATERIAL 8
#define FFL_FEATURE_SPOT 16
#define FFL_FEATURE_ATTENUATION 32
#define FFL_FEATURE_UNBOUNDED 64
#define FFL_FEATURE_MODELVIEW 128 /* a modelview other than the identity */
#define FFL_FEATURE_ALL 255

#endif
