// An fflight scene's lights and materials as OpenGL fixed-function state,
// for the two places that hand a scene to Mesa (OSMesa): the reference's
// cross-check (tests/test_mesa.cpp) and the Mesa baseline (bench/mesa_bench.cpp).
// A GL context must be current; the lights are in eye coordinates already,
// so the modelview is the identity while they are set.
#pragma once

#include <GL/gl.h>

#include <cstddef>

#include "fflight/scene.hpp"

namespace fflight::gl {

inline void set_material(GLenum face, const material& m) {
    glMaterialfv(face, GL_EMISSION, &m.emission[0]);
    glMaterialfv(face, GL_AMBIENT, &m.ambient[0]);
    glMaterialfv(face, GL_DIFFUSE, &m.diffuse[0]);
    glMaterialfv(face, GL_SPECULAR, &m.specular[0]);
    glMaterialf(face, GL_SHININESS, m.shininess);
}

// GL_LIGHT0.. as the scene's lights, the others of `max_lights` off.
inline void set_lights(const scene& s, GLint max_lights) {
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    for (GLint i = 0; i < max_lights; ++i) glDisable(static_cast<GLenum>(GL_LIGHT0 + i));
    for (std::size_t i = 0; i < s.lights.size(); ++i) {
        const light& l = s.lights[i];
        const auto id = static_cast<GLenum>(GL_LIGHT0 + i);
        glLightfv(id, GL_AMBIENT, &l.ambient[0]);
        glLightfv(id, GL_DIFFUSE, &l.diffuse[0]);
        glLightfv(id, GL_SPECULAR, &l.specular[0]);
        glLightfv(id, GL_POSITION, &l.position[0]);
        glLightfv(id, GL_SPOT_DIRECTION, &l.spot_direction[0]);
        glLightf(id, GL_SPOT_EXPONENT, l.spot_exponent);
        glLightf(id, GL_SPOT_CUTOFF, l.spot_cutoff);
        glLightf(id, GL_CONSTANT_ATTENUATION, l.attenuation[0]);
        glLightf(id, GL_LINEAR_ATTENUATION, l.attenuation[1]);
        glLightf(id, GL_QUADRATIC_ATTENUATION, l.attenuation[2]);
        glEnable(id);
    }
}

}  // namespace fflight::gl
