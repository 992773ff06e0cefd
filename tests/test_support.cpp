#include "test_support.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>

#include "fflight/reference.hpp"

namespace fflight::test {

job one_vertex(const scene& s, glm::vec3 position, glm::vec3 normal, glm::vec4 color) {
    job j;
    j.scene = s;
    j.mesh = mesh::allocate(1, s.color_material.has_value());
    for (int k = 0; k < 3; ++k) {
        j.mesh.position_data()[k] = position[k];
        j.mesh.normal_data()[k] = normal[k];
    }
    if (s.color_material) {
        for (int k = 0; k < 4; ++k) j.mesh.color_data()[k] = color[k];
    }
    return j;
}

lit_colors run_reference(const job& j, std::vector<std::uint8_t>* ill_conditioned) {
    lit_colors out = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    reference_light(j, out, ill_conditioned);
    return out;
}

lit_colors run_engine(compute_backend& e, job& j, std::size_t device) {
    lit_colors out = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    job* jobs[] = {&j};
    lit_colors* outs[] = {&out};
    e.run(device, jobs, outs);
    return out;
}

namespace {
std::mutex engines_mutex;
std::map<std::pair<unsigned, variants>, std::unique_ptr<opencl_engine>>* engines = nullptr;

// The engines go before PoCL and its clang do: their destructors wait for the kernel variants still
// building on background threads (program_cache), which would otherwise run on in a clang whose
// statics exit() is tearing down (a crash or "LLVM ERROR: out of memory" after the last test).
// Registered with atexit once the first engine has loaded PoCL, so it runs before PoCL's own.
void destroy_engines() {
    std::lock_guard lock(engines_mutex);
    delete engines;
    engines = nullptr;
}
}  // namespace

opencl_engine& engine(unsigned width, variants v) {
    std::lock_guard lock(engines_mutex);
    if (!engines) engines = new std::map<std::pair<unsigned, variants>, std::unique_ptr<opencl_engine>>();
    auto& e = (*engines)[{width, v}];
    if (!e) {
        opencl_options o = opencl_options::from_environment();
        o.vector_width = width;
        o.specialize = v == variants::specialized;
        e = std::make_unique<opencl_engine>(o);
        static const bool registered = (std::atexit(destroy_engines), true);
        (void)registered;
    }
    return *e;
}

namespace {
glm::vec4 at(const host_buffer& b, std::size_t v) {
    REQUIRE(!b.empty());
    const float* f = b.as<float>() + 4 * v;
    return {f[0], f[1], f[2], f[3]};
}
}  // namespace

glm::vec4 front_of(const lit_colors& c, std::size_t v) { return at(c.front, v); }
glm::vec4 back_of(const lit_colors& c, std::size_t v) { return at(c.back, v); }
glm::vec4 front_secondary_of(const lit_colors& c, std::size_t v) { return at(c.front_secondary, v); }
glm::vec4 back_secondary_of(const lit_colors& c, std::size_t v) { return at(c.back_secondary, v); }

bool near(const glm::vec4& a, const glm::vec4& e, float eps) {
    for (int k = 0; k < 4; ++k) {
        if (std::isinf(e[k]) ? a[k] != e[k] : !(std::fabs(a[k] - e[k]) <= eps)) return false;
    }
    return true;
}

std::string str(const glm::vec4& v) {
    std::ostringstream s;
    s.precision(9);
    s << "(" << v.x << ", " << v.y << ", " << v.z << ", " << v.w << ")";
    return s.str();
}

temp_dir::temp_dir(const std::string& prefix) {
    const auto seed =
        std::random_device{}() ^ static_cast<unsigned>(std::chrono::steady_clock::now().time_since_epoch().count());
    path = std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(seed));
    std::filesystem::create_directories(path);
}

temp_dir::~temp_dir() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
}

void write_file(const std::string& path, const std::string& content) {
    std::ofstream out(path, std::ios::binary);
    out << content;
    REQUIRE(out.good());
}

}  // namespace fflight::test
