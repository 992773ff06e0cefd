// Scene jobs (JOB-FORMAT.md, "Scenes: many objects in one job"): every
// object of a random scene lit as the single job it stands for, bit for bit
// on the OpenCL path (the same generic program, the same records), whole,
// in slices and batched beside single jobs; the reference the same; and the
// scene within tolerance of the reference.
#include <catch2/catch.hpp>

#include <random>
#include <vector>

#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "slice_support.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::test;

namespace {

constexpr std::uint64_t base_seed = 20261219;

// A random scene of 1 to 50 objects (0 to 300 vertices each, mixed flags,
// two-sided, separate specular, color material on some), the shared fields
// from the first random job.
job mixed_scene(std::mt19937_64& rng, std::size_t max_objects = 50) {
    random_scene_options o;
    std::vector<job> parts;
    const std::size_t n = 1 + rng() % max_objects;
    for (std::size_t k = 0; k < n; ++k) {
        o.vertices = rng() % 301;
        if (rng() % 10 == 0) o.vertices = 0;  // an empty object now and then
        parts.push_back(random_job(rng, o));
    }
    std::vector<const job*> ptrs;
    for (const job& p : parts) ptrs.push_back(&p);
    return make_scene(parts.front().scene, ptrs);
}

// Object `k`'s colors in `c` (the scene's) as a single job's.
lit_colors object_colors(const job& j, const lit_colors& c, std::size_t k) {
    const scene_object& o = j.objects[k];
    lit_colors out = lit_colors::allocate(j.scene, o.vertex_count);
    const std::size_t bpv = lit_colors::bytes_per_vertex(c.format);
    const host_buffer* from[] = {&c.front, &c.back, &c.front_secondary, &c.back_secondary};
    host_buffer* to[] = {&out.front, &out.back, &out.front_secondary, &out.back_secondary};
    for (int i = 0; i < 4; ++i) {
        if (!from[i]->empty() && o.vertex_count) {
            std::memcpy(to[i]->data(), from[i]->data() + o.first * bpv, o.vertex_count * bpv);
        }
    }
    return out;
}

// Every object of `j` lit in `got` exactly as its single job on `e`.
void check_objects_exact(opencl_engine& e, const job& j, const lit_colors& got) {
    for (std::size_t k = 0; k < j.objects.size(); ++k) {
        job single = object_job(j, k);
        const lit_colors alone = run_engine(e, single);
        INFO("object " << k << " of " << j.objects.size() << " (" << j.objects[k].vertex_count << " vertices)");
        CHECK(first_difference(object_colors(j, got, k), alone) == -1);
    }
}

}  // namespace

TEST_CASE("a scene's objects are lit exactly as the single jobs they stand for, on OpenCL", "[opencl][scenes]") {
    for (unsigned width : {1u, 8u, 16u}) {
        opencl_engine& e = engine(width);
        for (std::uint64_t s = 0; s < 8; ++s) {
            std::mt19937_64 rng(base_seed + s);
            job j = mixed_scene(rng);
            INFO("width " << width << ", seed " << base_seed + s << ", " << j.objects.size() << " objects");
            const lit_colors got = run_engine(e, j);
            check_objects_exact(e, j, got);
            // And within tolerance of the reference, object by object.
            for (std::size_t k = 0; k < j.objects.size(); ++k) {
                const job single = object_job(j, k);
                const color_difference d = compare_to_reference(single, object_colors(j, got, k), color_tolerance);
                INFO("object " << k << ": " << d.describe());
                CHECK(d.within(color_tolerance));
            }
        }
    }
}

TEST_CASE("the reference lights a scene's objects exactly as single jobs", "[reference][scenes]") {
    for (std::uint64_t s = 0; s < 6; ++s) {
        std::mt19937_64 rng(base_seed + 100 + s);
        const job j = mixed_scene(rng);
        const lit_colors got = run_reference(j);
        for (std::size_t k = 0; k < j.objects.size(); ++k) {
            const lit_colors alone = run_reference(object_job(j, k));
            INFO("seed " << base_seed + 100 + s << ", object " << k);
            CHECK(first_difference(object_colors(j, got, k), alone) == -1);
        }
    }
}

TEST_CASE("a scene in slices, and batched beside single jobs, is lit as whole", "[opencl][scenes]") {
    opencl_engine& e = engine(8);
    std::mt19937_64 rng(base_seed + 200);
    job j = mixed_scene(rng);
    const lit_colors whole = run_engine(e, j);
    for (std::size_t slice : {std::size_t{7}, std::size_t{64}, std::size_t{333}}) {
        INFO("slice " << slice);
        lit_colors out = lit_colors::allocate(j.scene, j.mesh.vertex_count);
        for (std::size_t f = 0; f < j.mesh.vertex_count; f += slice) {
            const work_item w{&j, &out, f, std::min(slice, j.mesh.vertex_count - f)};
            e.run(0, std::span<const work_item>(&w, 1));
        }
        for (std::size_t k = 0; k < j.objects.size(); ++k) {
            INFO("object " << k);
            CHECK(first_difference(object_colors(j, out, k), object_colors(j, whole, k)) == -1);
        }
    }
    // One launch: a single job, the scene, another scene, a single job.
    random_scene_options o;
    o.vertices = 77;
    job a = random_job(rng, o), b = random_job(rng, o);
    job j2 = mixed_scene(rng, 5);
    lit_colors oa = lit_colors::allocate(a.scene, a.mesh.vertex_count), ob = lit_colors::allocate(b.scene, 77);
    lit_colors oj = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    lit_colors oj2 = lit_colors::allocate(j2.scene, j2.mesh.vertex_count);
    const work_item items[] = {work_item::whole(a, oa), work_item::whole(j, oj), work_item::whole(j2, oj2),
                               work_item::whole(b, ob)};
    e.run(0, items);
    CHECK(first_difference(oa, run_engine(e, a)) == -1);
    CHECK(first_difference(ob, run_engine(e, b)) == -1);
    check_objects_exact(e, j, oj);
    check_objects_exact(e, j2, oj2);
}

TEST_CASE("a scene of one object answers as the single job; empty objects answer nothing", "[opencl][scenes]") {
    opencl_engine& e = engine();
    std::mt19937_64 rng(base_seed + 300);
    random_scene_options o;
    o.vertices = 123;
    job single = random_job(rng, o);
    job one = make_scene(single.scene, {&single});
    REQUIRE(one.objects.size() == 1);
    const lit_colors got = run_engine(e, one);
    CHECK(first_difference(object_colors(one, got, 0), run_engine(e, single)) == -1);
    CHECK(first_difference(object_colors(one, run_reference(one), 0), run_reference(single)) == -1);

    o.vertices = 0;
    job empty = random_job(rng, o);
    job with_empty = make_scene(single.scene, {&empty, &single, &empty});
    REQUIRE(with_empty.objects.size() == 3);
    CHECK(with_empty.objects[0].vertex_count == 0);
    CHECK(with_empty.objects[1].first == 0);
    const lit_colors got2 = run_engine(e, with_empty);
    CHECK(first_difference(object_colors(with_empty, got2, 1), run_engine(e, single)) == -1);
    CHECK(object_colors(with_empty, got2, 0).vertex_count == 0);

    job only_empty = make_scene(single.scene, {&empty, &empty});
    CHECK(only_empty.mesh.vertex_count == 0);
    const lit_colors none = run_engine(e, only_empty);
    CHECK(none.vertex_count == 0);
}

TEST_CASE("a scene's objects start on multiples of mesh::pad_vertices, padded with zeros", "[scenes]") {
    std::mt19937_64 rng(base_seed + 400);
    const job j = mixed_scene(rng);
    std::size_t at = 0;
    for (const scene_object& o : j.objects) {
        CHECK(o.first == at);
        CHECK(o.first % mesh::pad_vertices == 0);
        for (std::size_t v = o.first + o.vertex_count; v < o.first + mesh::padded(o.vertex_count); ++v) {
            CHECK(j.mesh.position_data()[3 * v] == 0.0f);
        }
        at += mesh::padded(o.vertex_count);
    }
    CHECK(j.mesh.vertex_count == at);
}
