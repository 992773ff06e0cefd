// The benchmark scene of the performance issue, so that every figure
// (kernel, reference, end to end) is measured on the same work: N vertices
// uniform in [-3,3]³ with random unit normals; positional spotlights around
// the origin aimed at it (cube corners for 8, a sphere otherwise), cutoff
// 45°, exponent 8, attenuation (1, 0.1, 0.01); a specular material with
// shininess 32; infinite viewer, one-sided, clamped.
//
// coherent_benchmark_job is the same scene on a "scanned-like" mesh instead
// of the random vertices: a bumpy closed surface, as a scanner or a mesher
// would deliver it, its vertices in spatially coherent order, so that
// neighbouring vertices (one work-item's vector) have nearly the same
// position and normal and mostly agree on inside/outside a spotlight's cone
// and facing/away from a light.
#pragma once

#include <cstdint>

#include "fflight/scene.hpp"

namespace fflight {

scene benchmark_scene(std::size_t lights);
job benchmark_job(std::size_t vertices, std::size_t lights, std::uint64_t seed = 1);
// The benchmark job's mesh cut into `objects` objects of (nearly) equal
// size, under the same lights: object 0 as the benchmark job (the identity
// modelview and its material), each other turned about y by its own angle
// and moved a little, with its own diffuse color and shininess.
// The benchmark scene's lights and material (benchmark_scene(lights)) on a
// coherent surface of `vertices` vertices: an ellipsoid of semi-axes 2.0,
// 1.8, 1.92 (x, y, z) centered at the origin, its radius modulated by ±3%
// smooth bumps (two products of sines in latitude and longitude, phases from
// `seed`), sampled on a latitude/longitude grid of R rows × C columns
// (R = round(sqrt(vertices / 2)), C = ceil(vertices / R); the last row may be
// partial) in row order (row by row, west to east), each vertex then
// displaced along its normal by deterministic noise of at most ±0.002 (a
// scanner's noise; seeded by `seed`). Normals are those of the smooth surface
// (central differences of the parametrization, in double), unit length,
// outward. Every vertex lies inside [-2.1,2.1]³ (so inside the benchmark
// scene's [-3,3]³). With 8 lights (the cube corners (±1.5)³, 2.6 from the
// origin, aimed at it) about 11% of the vertex-lights are lit (inside the
// cone and facing the light; the random benchmark mesh: 25%), and about 11%
// of the light × 16-consecutive-vertex pairs lie wholly outside the cone:
// a mesh on which skipping whole vectors (outside a cone, or facing away)
// can pay, as on a real one. (At semi-axes 2.5, 2.25, 2.4 the lights would
// sit just outside the surface and light only 0.5% of it.)
job coherent_benchmark_job(std::size_t vertices, std::size_t lights, std::uint64_t seed = 1);
job benchmark_scene_job(std::size_t vertices, std::size_t lights, std::size_t objects, std::uint64_t seed = 1);

}  // namespace fflight
