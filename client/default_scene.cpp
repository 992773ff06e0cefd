#include "default_scene.hpp"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace fflight::client {

scene default_scene(const triangle_mesh& mesh) {
    glm::vec3 lo(0.0f), hi(0.0f);
    if (!mesh.positions.empty()) {
        lo = hi = mesh.positions.front();
        for (const auto& p : mesh.positions) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
    }
    const glm::vec3 center = 0.5f * (lo + hi);
    const float radius = std::max(0.5f * glm::length(hi - lo), 1e-6f);

    scene s;
    glm::mat4 m(1.0f);
    m = glm::translate(m, glm::vec3(0.0f, 0.0f, -4.0f));
    m = glm::rotate(m, glm::radians(20.0f), glm::vec3(1.0f, 0.0f, 0.0f));
    m = glm::rotate(m, glm::radians(-30.0f), glm::vec3(0.0f, 1.0f, 0.0f));
    m = glm::scale(m, glm::vec3(1.0f / radius));
    m = glm::translate(m, -center);
    s.modelview = m;
    s.normalize = true;  // the scale would shrink the normals

    s.front.ambient = {0.25f, 0.2f, 0.16f, 1.0f};
    s.front.diffuse = {0.78f, 0.62f, 0.46f, 1.0f};
    s.front.specular = {0.55f, 0.55f, 0.5f, 1.0f};
    s.front.shininess = 48.0f;

    light key = light::gl_default(0);  // warm spotlight from above right
    key.position = {3.0f, 4.0f, 0.0f, 1.0f};
    key.spot_direction = glm::vec3(0.0f, 0.0f, -4.0f) - glm::vec3(3.0f, 4.0f, 0.0f);
    key.spot_cutoff = 40.0f;
    key.spot_exponent = 4.0f;
    key.diffuse = {1.0f, 0.93f, 0.8f, 1.0f};
    key.specular = {1.0f, 0.95f, 0.85f, 1.0f};
    key.attenuation = {0.6f, 0.04f, 0.004f};

    light fill = light::gl_default(1);  // cool fill from the left
    fill.position = {-1.0f, 0.2f, 0.6f, 0.0f};
    fill.diffuse = {0.22f, 0.28f, 0.42f, 1.0f};

    light rim = light::gl_default(2);  // a rim from behind
    rim.position = {0.3f, 0.6f, -1.0f, 0.0f};
    rim.diffuse = {0.35f, 0.35f, 0.4f, 1.0f};
    rim.specular = {0.6f, 0.6f, 0.7f, 1.0f};

    s.lights = {key, fill, rim};
    s.light_model.ambient = {0.08f, 0.08f, 0.1f, 1.0f};
    s.light_model.local_viewer = true;
    return s;
}

}  // namespace fflight::client
