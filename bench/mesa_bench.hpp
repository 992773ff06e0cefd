// Mesa's fixed-function lighting (OSMesa; llvmpipe where Mesa has it) as a
// benchmark baseline (issue 19: "Mesa's llvmpipe, feedback mode, the
// fixed-function lighting a user already has"): the lights and material of
// a job set once as GL state, then every vertex drawn as GL_POINTS in
// feedback mode (glRenderMode(GL_FEEDBACK), GL_3D_COLOR), which returns
// each vertex's window position and lit, clamped color. The projection is
// an orthographic box around all the vertices, so none is clipped.
//
// Built only when pkg-config finds osmesa (FFLIGHT_BENCH_MESA).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "fflight/scene.hpp"

namespace fflight::bench {

// Floats a point takes in a GL_3D_COLOR feedback buffer: the token, x y z, r g b a.
constexpr std::size_t mesa_floats_per_point = 8;

class mesa_lighting {
  public:
    // One OSMesa context for the process, made current; throws
    // std::runtime_error if OSMesa cannot make one.
    mesa_lighting();
    ~mesa_lighting();
    mesa_lighting(const mesa_lighting&) = delete;
    mesa_lighting& operator=(const mesa_lighting&) = delete;

    // GL_RENDERER (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    std::string renderer() const;

    // Sets the job's scene as GL state (lights, front material, light model,
    // modelview) and a projection around its vertices; the job must be
    // one-sided and clamped, without color material. Also points the vertex
    // arrays at its mesh.
    void set_job(const job& j);

    // Draws the job's vertices (the one of the last set_job) as GL_POINTS
    // in feedback mode into `buffer` (resized to fit), with glDrawArrays
    // (`arrays`) or glBegin/glNormal3fv/glVertex3fv/glEnd; returns the floats
    // GL wrote (mesa_floats_per_point per point when nothing was clipped), or
    // a negative number if the buffer overflowed.
    long feedback(const job& j, std::vector<float>& buffer, bool arrays);
};

// The colors in a feedback buffer of `floats` floats that holds points
// only: 4 floats (RGBA) per point appended to `colors`. Throws
// std::runtime_error on any other token.
void mesa_point_colors(const std::vector<float>& buffer, long floats, std::vector<float>& colors);

}  // namespace fflight::bench
