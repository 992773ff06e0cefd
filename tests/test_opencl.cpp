// The OpenCL path against the equation (the hand-worked cases) and against
// the CPU reference (random scenes over every feature), at every kernel
// width, alone and batched, from 0 to millions of vertices and up to 1024
// lights. Tolerance: fflight::color_tolerance (1e-5, relative above 1).
#include <atomic>
#include <cstdio>
#include <future>
#include <iostream>
#include <random>
#include <thread>

#include "fflight/benchmark_scene.hpp"
#include "fflight/dispatcher.hpp"
#include "fflight/kernel_records.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "hand_cases.hpp"
#include "layout.h"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;

namespace {

constexpr std::uint64_t base_seed = 20261213;

// Random jobs for `seed`; returns the worst difference, printing it.
color_difference check_random(opencl_engine& e, std::uint64_t seed, const random_scene_options& o) {
    std::mt19937_64 rng(seed);
    job j = random_job(rng, o);
    std::vector<std::uint8_t> ill;
    const lit_colors expected = run_reference(j, &ill);
    const lit_colors got = run_engine(e, j);
    return compare(expected, got, &ill);
}

}  // namespace

TEST_CASE("OpenCL computes each hand-worked case, at every vector width", "[opencl]") {
    for (unsigned width : {1u, 4u, 8u, 16u}) {
        opencl_engine& e = engine(width);
        for (const hand_case& c : hand_cases()) {
            SECTION("width " + std::to_string(width) + ": " + c.name) {
                job j = one_vertex(c.s, c.position, c.normal, c.color);
                const lit_colors got = run_engine(e, j);
                CHECK_COLOR(front_of(got), c.front);
                if (c.back) CHECK_COLOR(back_of(got), *c.back);
                if (c.front_secondary) CHECK_COLOR(front_secondary_of(got), *c.front_secondary);
                if (c.back_secondary) CHECK_COLOR(back_secondary_of(got), *c.back_secondary);
            }
        }
    }
}

TEST_CASE("OpenCL matches the reference on random scenes with every feature", "[opencl]") {
    for (unsigned width : {1u, 4u, 8u, 16u}) {
        opencl_engine& e = engine(width);
        float worst = 0.0f;
        std::size_t skipped = 0, vertices = 0;
        random_scene_options o;
        o.allow_unorm8 = false;
        for (std::uint64_t k = 0; k < 60; ++k) {
            const std::uint64_t seed = base_seed + k;
            o.vertices = 1 + static_cast<std::size_t>((seed * 7919) % 997);  // odd sizes
            const color_difference d = check_random(e, seed, o);
            INFO("width " << width << ", seed " << seed << ": " << d.describe());
            REQUIRE(d.within(color_tolerance));
            worst = std::max(worst, d.worst);
            skipped += d.skipped;
            vertices += o.vertices;
        }
        std::cout << "random scenes, width " << width << ": 60 jobs, " << vertices << " vertices, worst difference "
                  << worst << " (" << skipped << " ill-conditioned vertices skipped)\n";
    }
}

TEST_CASE("OpenCL matches the reference on 8-bit colors within one step", "[opencl]") {
    opencl_engine& e = engine();
    random_scene_options o;
    o.allow_unclamped = false;
    o.allow_unorm8 = true;
    for (std::uint64_t k = 0; k < 40; ++k) {
        const std::uint64_t seed = base_seed + 1000 + k;
        std::mt19937_64 rng(seed);
        job j = random_job(rng, o);
        j.scene.output.format = color_format::unorm8;
        const color_difference d = compare_to_reference(j, run_engine(e, j), 1.0f);
        INFO("seed " << seed << ": " << d.describe());
        REQUIRE(d.within(1.0f));
    }
}

TEST_CASE("OpenCL on big meshes and many lights", "[opencl]") {
    opencl_engine& e = engine();
    random_scene_options o;
    SECTION("150001 vertices, 8 to 16 lights") {
        o.vertices = 150001;
        o.min_lights = 8;
        o.max_lights = 16;
        for (std::uint64_t seed : {base_seed + 2000, base_seed + 2001}) {
            const color_difference d = check_random(e, seed, o);
            INFO("seed " << seed << ": " << d.describe());
            CHECK(d.within(color_tolerance));
            std::cout << "150001 vertices, seed " << seed << ": worst difference " << d.worst << "\n";
        }
    }
    SECTION("150 lights") {
        o.vertices = 4099;
        o.min_lights = o.max_lights = 150;
        const color_difference d = check_random(e, base_seed + 2100, o);
        INFO(d.describe());
        CHECK(d.within(color_tolerance));
        std::cout << "150 lights: worst difference " << d.worst << "\n";
    }
    SECTION("1024 lights") {
        o.vertices = 777;
        o.min_lights = o.max_lights = 1024;
        o.allow_unclamped = false;
        const color_difference d = check_random(e, base_seed + 2200, o);
        INFO(d.describe());
        CHECK(d.within(color_tolerance));
        std::cout << "1024 lights: worst difference " << d.worst << "\n";
    }
    SECTION("2,000,003 vertices") {
        o.vertices = 2000003;
        o.min_lights = o.max_lights = 2;
        const color_difference d = check_random(e, base_seed + 2300, o);
        INFO(d.describe());
        CHECK(d.within(color_tolerance));
    }
}

TEST_CASE("OpenCL on 0, 1 and every size up to two vectors", "[opencl]") {
    opencl_engine& e = engine();
    random_scene_options o;
    for (std::size_t n = 0; n <= 33; ++n) {
        o.vertices = n;
        const color_difference d = check_random(e, base_seed + 3000 + n, o);
        INFO("vertices " << n << ": " << d.describe());
        CHECK(d.within(color_tolerance));
    }
}

TEST_CASE("a batch of different jobs in one launch matches each job alone", "[opencl]") {
    opencl_engine& e = engine();
    random_scene_options o;
    std::vector<job> jobs;
    std::vector<lit_colors> outputs;
    std::mt19937_64 rng(base_seed + 4000);
    for (int k = 0; k < 24; ++k) {
        o.vertices = static_cast<std::size_t>(k * 37 % 200);  // includes 0
        jobs.push_back(random_job(rng, o));
        outputs.push_back(lit_colors::allocate(jobs.back().scene, jobs.back().mesh.vertex_count));
    }
    // The batch shares one output format: 8-bit jobs go in their own launch.
    std::vector<job*> jp;
    std::vector<lit_colors*> op;
    for (std::size_t k = 0; k < jobs.size(); ++k) {
        jp.push_back(&jobs[k]);
        op.push_back(&outputs[k]);
    }
    e.run(0, jp, op);
    for (std::size_t k = 0; k < jobs.size(); ++k) {
        const color_difference d = compare_to_reference(jobs[k], outputs[k], color_tolerance);
        INFO("job " << k << " of the batch: " << d.describe());
        CHECK(d.within(color_tolerance));
    }
}

TEST_CASE("the engine is safe for concurrent callers through the dispatcher", "[opencl]") {
    opencl_options options = opencl_options::from_environment();
    options.devices = "auto:split";  // one sub-device per core: several devices
    auto backend = std::make_unique<opencl_engine>(options);
    const std::size_t devices = backend->device_count();
    CHECK(devices >= 1);
    dispatcher d(std::move(backend));
    std::atomic<int> bad{0}, done{0};
    std::vector<std::thread> clients;
    for (int t = 0; t < 4; ++t) {
        clients.emplace_back([&, t] {
            random_scene_options o;
            for (int k = 0; k < 25; ++k) {
                const std::uint64_t seed = base_seed + 5000 + static_cast<std::uint64_t>(t * 100 + k);
                std::mt19937_64 rng(seed);
                o.vertices = 50 + static_cast<std::size_t>(k * 13);
                auto j = std::make_unique<job>(random_job(rng, o));
                auto expected = std::make_shared<lit_colors>(run_reference(*j));
                std::mt19937_64 again(seed);  // the same job, kept for the oracle (jobs are not copied)
                auto original = std::make_shared<job>(random_job(again, o));
                std::promise<void> finished;
                auto f = finished.get_future();
                const auto admitted = d.submit(std::move(j), [&, expected, original, seed](job_outcome&& out) {
                    const color_difference diff =
                        compare_to_reference(*original, *expected, out.colors, color_tolerance);
                    if (out.error || !diff.within(color_tolerance)) {
                        ++bad;
                        std::printf("seed %llu: %s\n", static_cast<unsigned long long>(seed), diff.describe().c_str());
                    }
                    ++done;
                    finished.set_value();
                });
                if (admitted != dispatcher::admission::accepted) {
                    ++bad;
                    continue;
                }
                f.wait();
            }
        });
    }
    for (auto& c : clients) c.join();
    CHECK(bad.load() == 0);
    CHECK(done.load() == 100);
}

TEST_CASE("programs are built once per variant and reused", "[opencl]") {
    opencl_engine& e = engine(0, variants::specialized);
    random_scene_options o;
    for (std::uint64_t k = 0; k < 10; ++k) check_random(e, base_seed + 6000 + k, o);
    e.wait_for_builds();  // the variants these jobs asked for
    const std::size_t built = e.program_count();
    for (std::uint64_t k = 0; k < 10; ++k) {
        const color_difference d = check_random(e, base_seed + 6000 + k, o);  // now on their own variants
        INFO(d.describe());
        CHECK(d.within(color_tolerance));
    }
    CHECK(e.program_count() == built);
}

TEST_CASE("the identity modelview's variants (no transform) match the reference", "[opencl]") {
    // GL's default modelview compiles the transform out (FFL_FEATURE_MODELVIEW
    // off); the same scenes with a modelview that is not the identity (a
    // uniform scale by 1 + 2^-10) keep it.
    opencl_engine& e = engine(0, variants::specialized);
    random_scene_options o;
    auto make = [&](std::uint64_t k, bool identity) {
        std::mt19937_64 rng(base_seed + 7000 + k);
        job j = random_job(rng, o);
        j.scene.modelview = glm::mat4(identity ? 1.0f : 1.0f + 1.0f / 1024);
        j.scene.modelview[3][3] = 1.0f;
        return j;
    };
    std::vector<job> jobs;
    for (std::uint64_t k = 0; k < 12; ++k) {
        jobs.push_back(make(k, true));
        jobs.push_back(make(k, false));
    }
    for (job& j : jobs) run_engine(e, j);  // asks for their variants
    e.wait_for_builds();
    for (job& j : jobs) {
        const color_difference d = compare_to_reference(j, run_engine(e, j), color_tolerance);
        INFO(d.describe());
        CHECK(d.within(color_tolerance));
    }
    CHECK((kernel_features(jobs[0].scene) & FFL_FEATURE_MODELVIEW) == 0);
    CHECK((kernel_features(jobs[1].scene) & FFL_FEATURE_MODELVIEW) != 0);
}

TEST_CASE("the default vector width is twice the device's preferred float width, up to 16", "[opencl]") {
    CHECK(default_vector_width(16) == 16);
    CHECK(default_vector_width(32) == 16);
    CHECK(default_vector_width(8) == 16);  // AVX2: two 256-bit registers a value
    CHECK(default_vector_width(4) == 8);
    CHECK(default_vector_width(2) == 4);
    CHECK(default_vector_width(1) == 1);  // 2 is not a width lighting.cl is written for
    CHECK(default_vector_width(0) == 1);

    // The engine left to choose applies it to its devices' smallest preference.
    opencl_engine& e = engine(0);
    cl_uint count = 0;
    REQUIRE(clGetPlatformIDs(0, nullptr, &count) == CL_SUCCESS);
    std::vector<cl_platform_id> platforms(count);
    REQUIRE(clGetPlatformIDs(count, platforms.data(), nullptr) == CL_SUCCESS);
    unsigned preferred = 0;
    for (cl_platform_id p : platforms) {
        if (cl::platform_string(p, CL_PLATFORM_NAME) != e.platform_name()) continue;
        cl_uint n = 0;
        REQUIRE(clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &n) == CL_SUCCESS);
        std::vector<cl_device_id> ids(n);
        REQUIRE(clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, n, ids.data(), nullptr) == CL_SUCCESS);
        for (std::size_t d = 0; d < e.device_count(); ++d) {
            for (cl_device_id id : ids) {
                // an engine's device is named after its OpenCL device (" #k" or a split after it)
                if (e.device(d).name.rfind(cl::device_string(id, CL_DEVICE_NAME), 0) != 0) continue;
                const auto mine = cl::device_value<cl_uint>(id, CL_DEVICE_PREFERRED_VECTOR_WIDTH_FLOAT);
                preferred = preferred == 0 ? mine : std::min(preferred, mine);
            }
        }
    }
    INFO("preferred float width " << preferred);
    REQUIRE(preferred > 0);
    for (std::size_t d = 0; d < e.device_count(); ++d) {
        CHECK(e.device(d).vector_width == default_vector_width(preferred));
    }
}

TEST_CASE("kernel records: the exponents every record of a launch shares", "[opencl][exponents]") {
    const auto spot = [](float e) {
        light l = light::gl_default(1);
        l.position = glm::vec4(1.0f, 2.0f, 3.0f, 1.0f);
        l.spot_cutoff = 40.0f;
        l.spot_exponent = e;
        return l;
    };
    const auto scene_of = [](std::vector<light> lights, float front, float back, bool two_side) {
        scene s;
        s.lights = std::move(lights);
        s.front.shininess = front;
        s.back.shininess = back;
        s.light_model.two_side = two_side;
        return s;
    };
    kernel_records r;
    CHECK(r.spot_exponent == kernel_records::exponent_unused);
    CHECK(r.shininess_front == kernel_records::exponent_unused);
    r.append(scene_of({spot(8.0f), spot(8.0f)}, 32.0f, 5.0f, false));
    CHECK(r.spot_exponent == 8);
    CHECK(r.shininess_front == 32);
    CHECK(r.shininess_back == kernel_records::exponent_unused);  // one-sided: the back is not lit
    r.append(scene_of({spot(8.0f)}, 32.0f, 7.0f, true));
    CHECK(r.spot_exponent == 8);
    CHECK(r.shininess_front == 32);
    CHECK(r.shininess_back == 7);
    r.append(scene_of({spot(9.0f)}, 32.0f, 7.0f, true));  // another spot exponent
    CHECK(r.spot_exponent == kernel_records::exponent_mixed);
    CHECK(r.shininess_front == 32);
    r.append(scene_of({spot(8.0f)}, 32.0f, 7.0f, true));  // mixed stays mixed
    CHECK(r.spot_exponent == kernel_records::exponent_mixed);

    r.clear();
    CHECK(r.spot_exponent == kernel_records::exponent_unused);
    CHECK(r.shininess_back == kernel_records::exponent_unused);
    light directional = spot(3.0f);
    directional.position.w = 0.0f;  // no spot factor per vertex: its exponent is not read
    r.append(scene_of({directional, spot(0.0f)}, 32.5f, 128.0f, true));
    CHECK(r.spot_exponent == 0);
    CHECK(r.shininess_front == kernel_records::exponent_mixed);  // not an integer
    CHECK(r.shininess_back == 128);
}

TEST_CASE("variants with a launch's exponents as constants match the reference", "[opencl][exponents]") {
    // Spot exponent, front and back shininess (two-sided where the back has
    // one): on each side of the powers' thresholds (FFL_DIRECT_POWER_MAX 16,
    // FFL_PLAIN_POWER_MAX 32), odd and even, 0 and 128; the first is the
    // benchmark scene's.
    struct exponents {
        float spot, front, back;
        bool two_side;
    };
    const exponents cases[] = {
        {8, 32, 1, false}, {0, 128, 1, true}, {7, 16, 17, true}, {33, 0, 32, true}, {128, 33, 7, true}};
    opencl_options options = opencl_options::from_environment();
    options.specialize = true;
    opencl_engine e(options);  // its own: the shared one may have reached its bound
    random_scene_options o;
    o.min_lights = 1;
    std::vector<job> jobs;
    for (const exponents& c : cases) {
        std::mt19937_64 rng(base_seed + 8000 + jobs.size());
        job j = random_job(rng, o);
        for (light& l : j.scene.lights) l.spot_exponent = c.spot;
        j.scene.front.shininess = c.front;
        j.scene.back.shininess = c.back;
        j.scene.light_model.two_side = c.two_side;
        jobs.push_back(std::move(j));
    }
    for (job& j : jobs) run_engine(e, j);  // asks for their variants
    e.wait_for_builds();
    const std::size_t built = e.exponent_program_count();
    CHECK(built > 0);
    for (job& j : jobs) {
        INFO("spot exponent " << j.scene.lights.front().spot_exponent << ", shininess " << j.scene.front.shininess
                              << " / " << j.scene.back.shininess);
        const color_difference d = compare_to_reference(j, run_engine(e, j), color_tolerance);  // now on their own
        INFO(d.describe());
        CHECK(d.within(color_tolerance));
    }

    // A job with exponents not seen before asks for one more variant, and
    // the same job again for none.
    std::mt19937_64 rng(base_seed + 8000);
    job fresh = random_job(rng, o);
    fresh.scene.light_model.two_side = false;
    for (light& l : fresh.scene.lights) l.spot_exponent = 3.0f;
    fresh.scene.front.shininess = 5.0f;
    run_engine(e, fresh);
    e.wait_for_builds();
    CHECK(e.exponent_program_count() == built + 1);
    const color_difference d = compare_to_reference(fresh, run_engine(e, fresh), color_tolerance);
    INFO(d.describe());
    CHECK(d.within(color_tolerance));
    CHECK(e.exponent_program_count() == built + 1);
}

TEST_CASE("exponent variants are bounded: past the bound, launches use the features' variant", "[opencl][exponents]") {
    opencl_options options = opencl_options::from_environment();
    options.specialize = true;
    options.exponent_variants = 1;
    opencl_engine e(options);
    random_scene_options o;
    o.min_lights = 1;
    for (float s : {3.0f, 4.0f, 5.0f}) {
        std::mt19937_64 rng(base_seed + 8100);
        job j = random_job(rng, o);
        for (light& l : j.scene.lights) l.spot_exponent = 2.0f;
        j.scene.front.shininess = j.scene.back.shininess = s;
        run_engine(e, j);
        e.wait_for_builds();
        CHECK(e.exponent_program_count() == 1);
        const color_difference d = compare_to_reference(j, run_engine(e, j), color_tolerance);
        INFO("shininess " << s << ": " << d.describe());
        CHECK(d.within(color_tolerance));
    }
}

TEST_CASE("the whole-vector shortcuts (outside the cone, facing away) match the reference on a coherent mesh",
          "[opencl]") {
    // Random vertices almost never put a whole vector outside a cone or
    // facing away; the coherent mesh does (test_benchmark_scene counts how
    // often), one-sided, and two-sided where only the cone's applies.
    opencl_engine& e = engine(0, variants::specialized);
    for (const bool two_side : {false, true}) {
        job j = coherent_benchmark_job(65536, 8);
        j.scene.light_model.two_side = two_side;
        j.scene.back.shininess = 12.0f;
        run_engine(e, j);
        e.wait_for_builds();
        const color_difference d = compare_to_reference(j, run_engine(e, j), color_tolerance);
        INFO((two_side ? "two-sided: " : "one-sided: ") << d.describe());
        CHECK(d.within(color_tolerance));
    }
}
