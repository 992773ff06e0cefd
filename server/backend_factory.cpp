#include "backend_factory.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

#include "fflight/compare.hpp"
#include "fflight/opencl_engine.hpp"
#include "fflight/reference.hpp"
#include "fflight/reference_backend.hpp"

namespace fflight::server {

std::unique_ptr<compute_backend> make_backend(const config& c) {
    if (c.device == "reference") {
        return std::make_unique<reference_backend>(std::max(1u, std::thread::hardware_concurrency()));
    }
    try {
        opencl_options o = c.opencl;
        o.defer_builds = true;  // until the warm-up job has run (main calls ready())
        return std::make_unique<opencl_engine>(o);
    } catch (const cl::build_error& e) {
        throw std::runtime_error(std::string("cannot build the OpenCL kernels: ") + e.what() + "\n" + e.log());
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("cannot use OpenCL: ") + e.what() +
                                 " (use --device reference for the CPU reference path)");
    }
}

namespace {

// 67 vertices (not a multiple of any vector width) on a sphere, every feature on.
job warm_up_job() {
    job j;
    scene& s = j.scene;
    s.light_model.two_side = true;
    s.light_model.local_viewer = true;
    s.light_model.color_control = color_control::separate_specular_color;
    s.color_material = color_material{face::front, color_material_mode::diffuse};
    s.front.specular = glm::vec4(0.5f, 0.5f, 0.5f, 1.0f);
    s.front.shininess = 16.0f;
    light spot = light::gl_default(0);
    spot.position = glm::vec4(1.0f, 2.0f, 3.0f, 1.0f);
    spot.spot_direction = glm::vec3(-1.0f, -2.0f, -3.0f);
    spot.spot_cutoff = 60.0f;
    spot.spot_exponent = 4.0f;
    spot.attenuation = glm::vec3(1.0f, 0.1f, 0.01f);
    light sun = light::gl_default(1);
    sun.diffuse = glm::vec4(0.4f, 0.4f, 0.6f, 1.0f);
    sun.position = glm::vec4(-1.0f, 1.0f, 1.0f, 0.0f);
    s.lights = {spot, sun};
    const std::size_t n = 67;
    j.mesh = mesh::allocate(n, true);
    for (std::size_t i = 0; i < n; ++i) {
        const float t = static_cast<float>(i) * 0.37f, u = static_cast<float>(i) * 0.11f;
        const glm::vec3 p(std::cos(t) * std::sin(u * 3.0f), std::sin(t) * std::sin(u * 3.0f), std::cos(u * 3.0f));
        for (int k = 0; k < 3; ++k) {
            j.mesh.position_data()[3 * i + k] = p[k];
            j.mesh.normal_data()[3 * i + k] = p[k];
        }
        for (int k = 0; k < 4; ++k) j.mesh.color_data()[4 * i + k] = 0.25f * static_cast<float>(k) + 0.1f;
    }
    return j;
}

}  // namespace

void warm_up(compute_backend& backend) {
    job j = warm_up_job();
    lit_colors expected = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    reference_light(j, expected);
    for (std::size_t d = 0; d < backend.device_count(); ++d) {
        lit_colors got = lit_colors::allocate(j.scene, j.mesh.vertex_count);
        job* jobs[] = {&j};
        lit_colors* outs[] = {&got};
        backend.run(d, jobs, outs);
        const color_difference diff = compare(expected, got);
        if (!diff.within(color_tolerance)) {
            throw std::runtime_error("device " + backend.device(d).path +
                                     " disagrees with the CPU reference on the warm-up job (" + diff.describe() +
                                     "): refusing to serve wrong colors");
        }
    }
}

}  // namespace fflight::server
