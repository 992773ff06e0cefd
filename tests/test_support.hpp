// What the tests share: one-vertex jobs, running a job on a path, the
// process-wide OpenCL engines (one per vector width: building costs a
// second), and printing seeds.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <glm/glm.hpp>

#include "fflight/compare.hpp"
#include "fflight/opencl_engine.hpp"
#include "fflight/scene.hpp"

namespace fflight::test {

job one_vertex(const scene& s, glm::vec3 position, glm::vec3 normal, glm::vec4 color = glm::vec4(1.0f));

lit_colors run_reference(const job& j, std::vector<std::uint8_t>* ill_conditioned = nullptr);
lit_colors run_engine(compute_backend& engine, job& j, std::size_t device = 0);

// Which of lighting.cl's programs an engine runs. generic: the one variant
// with every feature switched at run time, whatever the scene: a test checks
// that program, and builds nothing in the background (each random scene of
// the server's default would start a build of its own feature set: 240 for
// the random-scene test alone, minutes of PoCL on a cold cache, most of them
// finished after the test had run on the generic variant anyway).
// specialized: each job's own variant, as fflightd runs by default; a test
// waits for it (wait_for_builds) before it checks it.
enum class variants { generic, specialized };

// The engine for `width` vertices per work-item (0: the device's choice).
opencl_engine& engine(unsigned width = 0, variants v = variants::generic);

glm::vec4 front_of(const lit_colors& c, std::size_t vertex = 0);
glm::vec4 back_of(const lit_colors& c, std::size_t vertex = 0);
glm::vec4 front_secondary_of(const lit_colors& c, std::size_t vertex = 0);
glm::vec4 back_secondary_of(const lit_colors& c, std::size_t vertex = 0);

// Catch matcher-like check: every channel within `eps` of `expected`.
bool near(const glm::vec4& actual, const glm::vec4& expected, float eps = 1e-5f);
std::string str(const glm::vec4& v);

// A fresh directory under the system's temp directory (named PREFIX_<random>),
// removed with everything in it.
struct temp_dir {
    std::filesystem::path path;
    explicit temp_dir(const std::string& prefix);
    ~temp_dir();
    temp_dir(const temp_dir&) = delete;
    temp_dir& operator=(const temp_dir&) = delete;
    std::string file(const std::string& name) const { return (path / name).string(); }
};

// Writes `content` to `path` (binary), REQUIREing that it worked.
void write_file(const std::string& path, const std::string& content);

}  // namespace fflight::test

#define CHECK_COLOR(actual, expected)                                                      \
    do {                                                                                   \
        const glm::vec4 a_ = (actual), e_ = (expected);                                    \
        INFO("got " << fflight::test::str(a_) << ", expected " << fflight::test::str(e_)); \
        CHECK(fflight::test::near(a_, e_));                                                \
    } while (0)
