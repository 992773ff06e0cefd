#include "fflight/random_scene.hpp"

#include <algorithm>
#include <cmath>

#include "fflight/geometry.hpp"

namespace fflight {
namespace {

struct draw {
    std::mt19937_64& rng;
    float uniform(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); }
    bool chance(double p) { return std::bernoulli_distribution(p)(rng); }
    int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); }
    glm::vec3 direction() {
        for (;;) {
            const glm::vec3 v(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
            const float l = glm::length(v);
            if (l > 0.1f && l <= 1.0f) return v / l;
        }
    }
    glm::vec4 color(float lo = 0.0f, float hi = 1.0f) {
        return {uniform(lo, hi), uniform(lo, hi), uniform(lo, hi), uniform(0.0f, 1.0f)};
    }
    float exponent() {
        switch (pick(4)) {
            case 0:
                return 0.0f;
            case 1:
                return 128.0f;
            default:
                return uniform(0.5f, 64.0f);
        }
    }
};

glm::mat4 random_modelview(draw& d) {
    if (d.chance(0.2)) return glm::mat4(1.0f);
    // rotation · scale · translation; sometimes uniform scale (for
    // rescale_normal), sometimes not (for the inverse transpose).
    const glm::vec3 axis = d.direction();
    const float angle = d.uniform(0.0f, 6.2831853f);
    const float c = std::cos(angle), s = std::sin(angle), t = 1.0f - c;
    glm::mat3 R(t * axis.x * axis.x + c, t * axis.x * axis.y + s * axis.z, t * axis.x * axis.z - s * axis.y,
                t * axis.x * axis.y - s * axis.z, t * axis.y * axis.y + c, t * axis.y * axis.z + s * axis.x,
                t * axis.x * axis.z + s * axis.y, t * axis.y * axis.z - s * axis.x, t * axis.z * axis.z + c);
    glm::vec3 scale(d.uniform(0.5f, 2.0f));
    if (d.chance(0.5)) scale = glm::vec3(d.uniform(0.4f, 2.0f), d.uniform(0.4f, 2.0f), d.uniform(0.4f, 2.0f));
    glm::mat4 M(R * glm::mat3(glm::vec3(scale.x, 0, 0), glm::vec3(0, scale.y, 0), glm::vec3(0, 0, scale.z)));
    M[3] = glm::vec4(d.uniform(-1, 1), d.uniform(-1, 1), d.uniform(-3, -1), 1.0f);
    if (d.chance(0.1)) M *= 2.0f;  // w = 2: the eye position is divided by it
    return M;
}

material random_material(draw& d) {
    material m;
    m.emission = d.chance(0.5) ? d.color(0.0f, 0.3f) : glm::vec4(0, 0, 0, 1);
    m.ambient = d.color();
    m.diffuse = d.color();
    m.specular = d.chance(0.8) ? d.color() : glm::vec4(0, 0, 0, 1);
    m.shininess = d.exponent();
    return m;
}

light random_light(draw& d, std::size_t index, bool mesa_safe) {
    light l = light::gl_default(index);
    l.ambient = d.chance(0.6) ? d.color(0.0f, 0.4f) : glm::vec4(0, 0, 0, 1);
    l.diffuse = d.color(0.0f, 1.0f);
    l.specular = d.chance(0.8) ? d.color(0.0f, 1.0f) : glm::vec4(0, 0, 0, 1);
    const bool positional = d.chance(0.65);
    if (positional) {
        const float w = d.chance(0.8) ? 1.0f : d.uniform(0.5f, 2.0f);
        l.position = glm::vec4(d.uniform(-4, 4), d.uniform(-4, 4), d.uniform(-4, 4), 1.0f) * w;
    } else {
        l.position = glm::vec4(d.direction(), 0.0f);
    }
    if (d.chance(0.5)) {
        // Aim roughly at the origin, where the mesh is, so the cone matters.
        const glm::vec3 from = positional ? glm::vec3(l.position) / l.position.w : -glm::vec3(l.position);
        l.spot_direction = glm::vec3(safe_normalize(glm::dvec3(-from + 0.5f * d.direction()))) * d.uniform(0.5f, 2.0f);
        l.spot_cutoff = d.chance(0.15) ? 90.0f : d.uniform(5.0f, 89.0f);
        l.spot_exponent = d.exponent();
    }
    if (positional && d.chance(0.6)) {
        l.attenuation =
            glm::vec3(d.chance(0.8) ? d.uniform(0.2f, 2.0f) : 0.0f, d.uniform(0.0f, 0.5f), d.uniform(0.0f, 0.2f));
        if (l.attenuation[0] == 0.0f) l.attenuation[2] += 0.05f;  // never all zero
        if (mesa_safe && l.attenuation[0] == 0.0f) l.attenuation[0] = 0.1f;
    }
    return l;
}

}  // namespace

job random_job(std::mt19937_64& rng, const random_scene_options& options) {
    draw d{rng};
    job j;
    scene& s = j.scene;
    s.modelview = random_modelview(d);
    s.normalize = d.chance(0.5);
    s.rescale_normal = d.chance(0.3);
    s.front = random_material(d);
    s.back = random_material(d);
    const std::size_t lights =
        options.min_lights +
        static_cast<std::size_t>(d.pick(static_cast<int>(options.max_lights - options.min_lights + 1)));
    for (std::size_t i = 0; i < lights; ++i) s.lights.push_back(random_light(d, i, options.mesa_safe));
    s.light_model.ambient = d.color(0.0f, 0.4f);
    s.light_model.local_viewer = d.chance(0.5);
    s.light_model.two_side = d.chance(0.5);
    if (d.chance(0.4)) s.light_model.color_control = color_control::separate_specular_color;
    if (d.chance(0.4) && !(options.mesa_safe && s.light_model.two_side)) {
        s.color_material = color_material{static_cast<face>(d.pick(3)), static_cast<color_material_mode>(d.pick(5))};
    }
    if (options.allow_unclamped && d.chance(0.3)) s.output.clamp = false;
    if (options.allow_unorm8 && s.output.clamp && d.chance(0.3)) s.output.format = color_format::unorm8;

    if (options.mesa_safe) {
        // Mesa computes 0^0 wrongly for attenuated and spot lights.
        bool attenuated_or_spot = false;
        for (const light& l : s.lights) {
            attenuated_or_spot |=
                l.position.w != 0.0f && (l.attenuation != glm::vec3(1, 0, 0) || l.spot_cutoff != 180.0f);
        }
        if (attenuated_or_spot) {
            if (s.front.shininess == 0.0f) s.front.shininess = d.uniform(1.0f, 64.0f);
            if (s.back.shininess == 0.0f) s.back.shininess = d.uniform(1.0f, 64.0f);
        }
        s.output.clamp = true;
    }

    const std::size_t n = options.vertices;
    j.mesh = mesh::allocate(n, s.color_material.has_value());
    const float normal_scale = d.chance(0.5) ? 1.0f : d.uniform(0.7f, 1.4f);
    for (std::size_t v = 0; v < n; ++v) {
        const glm::vec3 p(d.uniform(-2, 2), d.uniform(-2, 2), d.uniform(-2, 2));
        glm::vec3 nrm = d.direction() * normal_scale * (d.chance(0.1) ? d.uniform(0.8f, 1.25f) : 1.0f);
        if (!options.mesa_safe && d.chance(0.005)) nrm = glm::vec3(0.0f);  // a zero normal
        for (int k = 0; k < 3; ++k) {
            j.mesh.position_data()[3 * v + k] = p[k];
            j.mesh.normal_data()[3 * v + k] = nrm[k];
        }
        if (s.color_material) {
            const glm::vec4 c = d.color();
            for (int k = 0; k < 4; ++k) j.mesh.color_data()[4 * v + k] = c[k];
        }
    }
    return j;
}

job random_scene_job(std::mt19937_64& rng, const random_scene_options& options, std::size_t objects) {
    // Cut points: `objects - 1` random places in [0, vertices].
    std::vector<std::size_t> cuts{0, options.vertices};
    for (std::size_t k = 1; k < objects; ++k) cuts.push_back(static_cast<std::size_t>(rng() % (options.vertices + 1)));
    std::sort(cuts.begin(), cuts.end());
    std::vector<job> parts;
    for (std::size_t k = 0; k < std::max<std::size_t>(objects, 1); ++k) {
        random_scene_options o = options;
        o.vertices = cuts[k + 1] - cuts[k];
        parts.push_back(random_job(rng, o));
    }
    std::vector<const job*> ptrs;
    for (const job& p : parts) ptrs.push_back(&p);
    return make_scene(parts.front().scene, ptrs);
}

}  // namespace fflight
