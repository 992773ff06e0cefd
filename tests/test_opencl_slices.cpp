// The OpenCL engine lighting slices of a job (work items of a vertex range):
// in place on vector boundaries, staged elsewhere, beside whole jobs in one
// launch, and through the dispatcher; every time equal bit for bit to the
// job lit whole by the same (generic) program.
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdio>
#include <future>
#include <random>
#include <vector>

#include "fflight/dispatcher.hpp"
#include "fflight/random_scene.hpp"
#include "slice_support.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;

namespace {

constexpr std::uint64_t seed = 20261218;

job make(std::uint64_t s, std::size_t vertices, color_format format = color_format::float32) {
    std::mt19937_64 rng(s);
    random_scene_options o;
    o.vertices = vertices;
    job j = random_job(rng, o);
    j.scene.output.format = format;
    return j;
}

// `j` lit by items [first, first + count) of `ranges`, one run each.
lit_colors sliced(opencl_engine& e, job& j, const std::vector<std::pair<std::size_t, std::size_t>>& ranges) {
    lit_colors out = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    for (const auto& [first, count] : ranges) {
        const work_item w{&j, &out, first, count};
        e.run(0, std::span<const work_item>(&w, 1));
    }
    return out;
}

std::vector<std::pair<std::size_t, std::size_t>> cut(std::size_t vertices, std::size_t slice) {
    std::vector<std::pair<std::size_t, std::size_t>> out;
    for (std::size_t f = 0; f < vertices; f += slice) out.emplace_back(f, std::min(slice, vertices - f));
    return out;
}

}  // namespace

TEST_CASE("slices lit one by one equal the whole job bit for bit", "[opencl][slices]") {
    opencl_engine& e = engine();
    const std::size_t W = e.device(0).vector_width;
    const std::size_t n = 40 * W + 3;  // no slice size below divides it
    for (const color_format format : {color_format::float32, color_format::unorm8}) {
        job j = make(seed + static_cast<int>(format), n, format);
        const lit_colors whole = run_engine(e, j);
        for (const std::size_t slice : {std::size_t{1}, W, 3 * W, 7 * W + 1, n - 1}) {
            INFO("width " << W << ", slice " << slice << ", format " << static_cast<int>(format));
            CHECK(first_difference(whole, sliced(e, j, cut(n, slice))) == -1);
        }
    }
}

TEST_CASE("a slice beside whole jobs in one launch lands in its own job's vertices", "[opencl][slices]") {
    opencl_engine& e = engine();
    const std::size_t W = e.device(0).vector_width;
    job big = make(seed + 10, 10 * W + 5), small = make(seed + 11, 37);
    const lit_colors big_whole = run_engine(e, big), small_whole = run_engine(e, small);
    lit_colors big_out = lit_colors::allocate(big.scene, big.mesh.vertex_count);
    lit_colors small_out = lit_colors::allocate(small.scene, small.mesh.vertex_count);
    // Unaligned ranges of the big job around a whole small one: staged.
    const std::size_t a = 2 * W + 1, b = 7 * W + 3;
    const work_item items[] = {{&big, &big_out, 0, a}, work_item::whole(small, small_out), {&big, &big_out, a, b - a}};
    e.run(0, items);
    const work_item rest{&big, &big_out, b, big.mesh.vertex_count - b};
    e.run(0, std::span<const work_item>(&rest, 1));
    CHECK(first_difference(big_whole, big_out) == -1);
    CHECK(first_difference(small_whole, small_out) == -1);
}

TEST_CASE("the dispatcher's slices on the engine equal the whole job", "[opencl][slices][dispatch]") {
    opencl_engine& e = engine();
    const std::size_t W = e.device(0).vector_width;
    const std::size_t n = 25 * W + 7;
    job j = make(seed + 20, n);
    const lit_colors whole = run_engine(e, j);

    // A dispatcher over the shared engine, which it must not own.
    struct borrowed final : compute_backend {
        opencl_engine& e;
        explicit borrowed(opencl_engine& engine) : e(engine) {}
        std::size_t device_count() const override { return 1; }
        const device_description& device(std::size_t i) const override { return e.device(i); }
        unsigned batch_key(const job& x) const override { return e.batch_key(x); }
        using compute_backend::run;
        void run(std::size_t d, std::span<const work_item> items) override { e.run(d, items); }
    };
    std::promise<job_outcome> result;
    dispatch_limits l;
    l.large_job_vertices = 1;
    l.slice_vertices = 3 * W - 1;  // rounded up to 3W
    dispatcher d(std::make_unique<borrowed>(e), l);
    REQUIRE(d.submit(std::make_unique<job>(make(seed + 20, n)),
                     [&](job_outcome&& o) { result.set_value(std::move(o)); }) == dispatcher::admission::accepted);
    job_outcome o = result.get_future().get();
    REQUIRE(!o.error);
    CHECK(o.stats.slices == (n + 3 * W - 1) / (3 * W));
    CHECK(first_difference(whole, o.colors) == -1);
}

// Not a test (hidden, run by name): the cost of slicing a 1M-vertex job of 8
// lights, the measurement behind --slice-vertices' default.
TEST_CASE("measure: a 1M-vertex job whole and in slices", "[.measure]") {
    opencl_engine& e = engine();
    std::mt19937_64 rng(seed + 30);
    random_scene_options o;
    o.vertices = 1u << 20;
    o.min_lights = 8;
    o.max_lights = 8;
    job j = random_job(rng, o);
    lit_colors out = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    const auto time = [&](std::size_t slice) {
        double best = 1e9;
        for (int r = 0; r < 5; ++r) {
            const auto start = std::chrono::steady_clock::now();
            for (std::size_t f = 0; f < j.mesh.vertex_count; f += slice) {
                const work_item w{&j, &out, f, std::min(slice, j.mesh.vertex_count - f)};
                e.run(0, std::span<const work_item>(&w, 1));
            }
            best = std::min(
                best, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
        }
        return best;
    };
    const double whole = time(j.mesh.vertex_count);
    std::printf("whole: %.2f ms\n", whole);
    for (const std::size_t slice : {8192, 16384, 32768, 65536, 131072}) {
        const double t = time(slice);
        std::printf("slice %zu: %.2f ms (%+.1f%%), %.3f ms a slice\n", slice, t, 100.0 * (t / whole - 1.0),
                    t / static_cast<double>((j.mesh.vertex_count + slice - 1) / slice));
    }
    CHECK(whole > 0);
}
