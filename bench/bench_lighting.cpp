// fflight_bench: the lighting paths on the benchmark scene
// (fflight::benchmark_job: positional attenuated spotlights, specular
// material), for 1k, 64k, 1M and 4M vertices × 1, 8 and 64 lights:
//
//   BM_reference/V/L        the CPU reference (double, one thread)
//   BM_kernel_resident/V/L  the OpenCL kernel alone, buffers resident
//   BM_kernel_copy/V/L      the kernel with the inputs written and outputs read back per launch
//   BM_engine_run/V/L       opencl_engine::run as the server calls it (one job,
//                           zero-copy host buffers wrapped per call)
//
// and, at 8 lights, the same scene on coherent meshes (issue 19):
//
//   BM_kernel_coherent/V/8       the kernel alone (resident) on the scanned-like
//                                surface of fflight::coherent_benchmark_job, 64k and 1M
//   BM_engine_run_coherent/V/8   engine.run on it, 1M
//   BM_engine_batch/1024/8/J     engine.run over J small jobs at once (a batch), us_per_job
//   BM_kernel_demo/V/8           the kernel alone on the client's demo mesh in its
//                                own vertex order (V: its vertex count, ~155k)
//
// and the baselines the targets are ratios to (64k and 1M vertices
// x 8 lights, benchmark scene, wall time):
//
//   BM_scalar/V/8          the plain scalar loop (bench/scalar_loop.hpp: one
//                          thread, float, glm); checked once against the
//                          reference (max difference ≤ 1e-4, or fflight_bench aborts)
//   BM_mesa/V/8            Mesa (OSMesa, llvmpipe): glRenderMode(GL_FEEDBACK),
//                          glDrawArrays(GL_POINTS), glRenderMode(GL_RENDER), the
//                          GL state set once outside the timing (bench/mesa_bench.hpp);
//                          checked once against the reference (≤ 1e-3); every
//                          vertex must come back (none clipped)
//   BM_mesa_immediate/V/8  the same with glBegin/glNormal3fv/glVertex3fv/glEnd
//                          (scripts/perf_report.py takes the faster of the two)
//                          (only when OSMesa was found at configure time)
//
// and the codec on the JSON path (64k and 1M vertices × 8 lights), each one
// thread, with a bytes_per_s counter (the JSON text's size):
//
//   BM_json_decode_request/V/L   the server parsing a job (json_bulk and simdjson)
//   BM_json_encode_response/V/L  the server writing its colors (std::to_chars)
//   BM_json_encode_request/V/L   the client writing a job
//   BM_json_decode_response/V/L  the client parsing the colors
//
// Every benchmark reports vertices_per_s and vertex_lights_per_s; the OpenCL
// ones also gflops_fraction and bytes_fraction: their throughput as a
// fraction of the machine's peak FMA rate and memory bandwidth, which
// measure_machine() probes at start (printed first, and recorded in the JSON
// context as machine_fma_gflops / machine_memory_gbs).
//
// Extra flag (before Google Benchmark's own): --probe_seconds=S, how long
// each probe runs (default 0.5).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "demo_mesh.hpp"
#include "fflight/benchmark_scene.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/opencl_engine.hpp"
#include "fflight/reference.hpp"
#include "fflight/scene.hpp"
#include "job_builder.hpp"
#include "machine_probe.hpp"
#include "scalar_loop.hpp"
#if FFLIGHT_BENCH_MESA
#include "mesa_bench.hpp"
#endif

namespace {

// Floating-point operations per vertex-light in kernels/lighting.cl, counted
// by reading the per-light code (light_loop: reach, shade, add_light) that
// the benchmark scene's specialized variant runs: positional light,
// attenuated, spotlight of exponent 8, specular light color, material
// shininess 32, infinite viewer, one-sided (the back-face terms are compiled
// out), not guarded. Counting: add, sub, mul, div, rsqrt, sqrt = 1 flop;
// fma = 2 flops (as the peak probe counts it); compares, selects,
// min/max/clamp, negations and integer work = 0.
//
//   reach()
//     d = P - V                                           3 sub        3
//     d2 = |d|^2 (dot3: mul + 2 fma)                                   5
//     inv_d = rsqrt(d2)                                                1
//     VP = d * inv_d                                      3 mul        3
//     dist = d2 * inv_d                                                1
//     k0 + k1 dist + k2 d2                                2 fma        4
//     att = 1 / denominator                                            1
//     x = -(VP . s) (dot3)                                             5
//     cos^2 = x * x * (1/|s|^2)                                        2
//     x^8 = power_of_square(cos^2, 8): 2 squarings, 1 product          3
//     att * spot                                                       1   = 29
//   shade()
//     n . VP (dot3)                                                    5
//     diffuse weight att_spot * max(n . VP, 0)                         1
//     h = VP + (0, 0, 1)                                  3 add        3
//     n . h (dot3)                                                     5
//     scale = (1/|n|^2) / (h . h) (dot3 + div)                         6
//     sin^2 = |n x h|^2 * scale (3 x (mul + fma), dot3, mul)          15
//     cos^2 = (n . h)^2 * scale                                        2
//     power_integer(32): 1 - sin^2, 4 squarings, 1 product             6
//     |n|^32 mantissa * power                                          1
//     att_spot * p, then scale2's 2 multiplies (|n|^32 < 1 in some
//       lane of nearly every 16-vertex chunk: the scaled branch)      3   = 47
//   add_light()
//     ambient, diffuse, specular sums: 3 rgb fma each     9 fma       18   = 18
//   total                                                                  94
//
// (26 of the 68 operations are FMAs: 94 flops.) Per-vertex work (the
// transforms and |n|^32 in double, the final color) is not included, so at 1
// light the fraction understates the kernel's arithmetic; rsqrt and division
// count 1 although PoCL expands them into several instructions.
constexpr double FLOPS_PER_VERTEX_LIGHT = 94.0;

// Bytes a vertex moves through memory at least: positions and normals in
// (2 × 3 floats), float32 RGBA out (4 floats).
constexpr double INPUT_BYTES_PER_VERTEX = 24.0;
constexpr double OUTPUT_BYTES_PER_VERTEX = 16.0;

// The reference runs at roughly 10-20 M vertex-lights/s on one thread; a
// combination is benchmarked only if one iteration stays under ~3 s at the
// slow end of that range: vertices × lights ≤ 32 M (so 1M×64, 4M×8 and
// 4M×64 are skipped).
constexpr double REFERENCE_MAX_VERTEX_LIGHTS = 32.0 * (1 << 20);

// Kernel launches timed per benchmark iteration: enough that a call of
// benchmark_kernel (which also creates the buffers and does a warm launch)
// times at least ~4 M vertex-lights, at most 64 launches.
int launches_for(std::size_t vertices, std::size_t lights) {
    const double work = static_cast<double>(vertices) * static_cast<double>(lights);
    return static_cast<int>(std::clamp(4.0 * (1 << 20) / work, 1.0, 64.0));
}

const std::size_t sizes[] = {std::size_t{1} << 10, std::size_t{64} << 10, std::size_t{1} << 20, std::size_t{4} << 20};
const std::size_t light_counts[] = {1, 8, 64};

fflight::bench::machine_limits limits;

// Created once, at the first OpenCL benchmark; null (and every OpenCL
// benchmark skipped with the error) if there is no usable device.
fflight::opencl_engine* engine(benchmark::State& state) {
    static std::string error;
    static std::unique_ptr<fflight::opencl_engine> e = [] {
        try {
            auto made = std::make_unique<fflight::opencl_engine>();
            const auto& d = made->device(0);
            std::fprintf(stderr, "OpenCL: %s, device 0 of %zu: %s, %u compute units, %u vertices per work-item\n",
                         made->platform_name().c_str(), made->device_count(), d.name.c_str(), d.compute_units,
                         d.vector_width);
            return made;
        } catch (const std::exception& x) {
            error = std::string("no OpenCL engine: ") + x.what();
            return std::unique_ptr<fflight::opencl_engine>();
        }
    }();
    if (!e) state.SkipWithError(error.c_str());
    return e.get();
}

// Which mesh a row lights, always under benchmark_scene(lights): the
// benchmark job's random vertices; the coherent "scanned-like" surface
// (fflight::coherent_benchmark_job); the client's demo mesh in its own
// vertex order (fflight::client::demo_mesh, its vertex count fixed).
enum class mesh_kind { random, coherent, demo };

// The demo mesh as a job under benchmark_scene(lights).
fflight::job demo_job(std::size_t lights) {
    return fflight::client::make_job(fflight::client::demo_mesh(), fflight::benchmark_scene(lights));
}

std::size_t demo_vertices() {
    static const std::size_t n = fflight::client::demo_mesh().vertex_count();
    return n;
}

// The meshes, generated once per kind and size (their meshes depend on the
// vertex count only); the scene is set per lights count.
struct work {
    fflight::job job;
    fflight::lit_colors out;
};

work& work_for(std::size_t vertices, std::size_t lights, mesh_kind kind = mesh_kind::random) {
    static std::map<std::pair<mesh_kind, std::size_t>, std::unique_ptr<work>> cache;
    auto& w = cache[{kind, vertices}];
    if (!w) {
        w = std::make_unique<work>();
        switch (kind) {
            case mesh_kind::random:
                w->job = fflight::benchmark_job(vertices, lights);
                break;
            case mesh_kind::coherent:
                w->job = fflight::coherent_benchmark_job(vertices, lights);
                break;
            case mesh_kind::demo:
                w->job = demo_job(lights);
                break;
        }
        w->out = fflight::lit_colors::allocate(w->job.scene, w->job.mesh.vertex_count);
        std::memset(w->out.front.data(), 0, w->out.front.size());  // first touch outside the timing
    }
    if (w->job.scene.lights.size() != lights) w->job.scene = fflight::benchmark_scene(lights);
    return *w;
}

// Rates as Google Benchmark's kIsRate counters (divided by the benchmark's
// own time: manual or real); the fractions are plain values computed from
// `seconds`, the same time measured here, so that they print without "/s".
void set_counters(benchmark::State& state, std::size_t vertices, std::size_t lights, double launches_per_iteration,
                  double seconds, bool fractions) {
    using benchmark::Counter;
    const double v = static_cast<double>(state.iterations()) * launches_per_iteration * static_cast<double>(vertices);
    const double vl = v * static_cast<double>(lights);
    state.counters["vertices_per_s"] = Counter(v, Counter::kIsRate);
    state.counters["vertex_lights_per_s"] = Counter(vl, Counter::kIsRate);
    if (fractions && seconds > 0) {
        state.counters["gflops_fraction"] = vl / seconds * FLOPS_PER_VERTEX_LIGHT / (limits.fma_gflops * 1e9);
        state.counters["bytes_fraction"] =
            v / seconds * (INPUT_BYTES_PER_VERTEX + OUTPUT_BYTES_PER_VERTEX) / (limits.memory_gbs * 1e9);
    }
    if (launches_per_iteration != 1.0) state.counters["launches_per_iter"] = launches_per_iteration;
}

double since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BM_reference(benchmark::State& state) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    work& w = work_for(vertices, lights);
    for (auto _ : state) {
        fflight::reference_light(w.job, w.out);
        benchmark::DoNotOptimize(w.out.front.data());
        benchmark::ClobberMemory();
    }
    set_counters(state, vertices, lights, 1.0, 0.0, false);
}

// One iteration: `launches` launches timed by benchmark_kernel (its own
// steady clock, excluding buffer creation and the warm launch), reported as
// the iteration's manual time; Time is therefore per `launches` launches.
void BM_kernel(benchmark::State& state, bool copy, mesh_kind kind = mesh_kind::random) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    work& w = work_for(vertices, lights, kind);
    fflight::opencl_engine* e = engine(state);
    if (!e) return;
    const int launches = launches_for(vertices, lights);
    double seconds = 0;
    for (auto _ : state) {
        const double per_launch = e->benchmark_kernel(0, w.job, w.out, launches, copy);
        state.SetIterationTime(per_launch * launches);
        seconds += per_launch * launches;
    }
    set_counters(state, vertices, lights, launches, seconds, true);
}

void BM_kernel_resident(benchmark::State& state) { BM_kernel(state, false); }
void BM_kernel_copy(benchmark::State& state) { BM_kernel(state, true); }
void BM_kernel_coherent(benchmark::State& state) { BM_kernel(state, false, mesh_kind::coherent); }
void BM_kernel_demo(benchmark::State& state) { BM_kernel(state, false, mesh_kind::demo); }

// run() of `jobs` in every iteration, after a warm-up: the first run starts
// building the jobs' specialized variant in the background (and uses the
// generic one meanwhile); the steady state is timed. Returns its seconds.
double timed_runs(benchmark::State& state, fflight::opencl_engine& e, std::span<fflight::job* const> jobs,
                  std::span<fflight::lit_colors* const> outputs) {
    e.run(0, jobs, outputs);
    e.wait_for_builds();
    e.run(0, jobs, outputs);
    const auto t0 = std::chrono::steady_clock::now();
    for (auto _ : state) {
        e.run(0, jobs, outputs);
        benchmark::ClobberMemory();
    }
    return since(t0);
}

void engine_run(benchmark::State& state, mesh_kind kind) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    work& w = work_for(vertices, lights, kind);
    fflight::opencl_engine* e = engine(state);
    if (!e) return;
    fflight::job* jobs[] = {&w.job};
    fflight::lit_colors* outputs[] = {&w.out};
    set_counters(state, vertices, lights, 1.0, timed_runs(state, *e, jobs, outputs), true);
}

void BM_engine_run(benchmark::State& state) { engine_run(state, mesh_kind::random); }
void BM_engine_run_coherent(benchmark::State& state) { engine_run(state, mesh_kind::coherent); }

// BM_engine_batch/V/L/J: J jobs of V vertices in one run(), as the
// dispatcher batches small jobs (staged side by side, one launch); the
// counter us_per_job is what each job costs the device worker at that batch
// size (the tail-latency issue: does a bigger batch cost more per job?).
// Engine time alone, on a machine otherwise idle: no I/O threads beside it.
void BM_engine_batch(benchmark::State& state) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    const auto count = static_cast<std::size_t>(state.range(2));
    fflight::opencl_engine* e = engine(state);
    if (!e) return;
    // J jobs of their own (their own memory, as a batch of clients' jobs has), one seed each.
    std::vector<fflight::job> owned;
    std::vector<fflight::lit_colors> colors;
    owned.reserve(count);
    colors.reserve(count);
    std::vector<fflight::job*> jobs;
    std::vector<fflight::lit_colors*> outputs;
    for (std::size_t k = 0; k < count; ++k) {
        owned.push_back(fflight::benchmark_job(vertices, lights, 1 + k));
        colors.push_back(fflight::lit_colors::allocate(owned.back().scene, vertices));
        jobs.push_back(&owned.back());
        outputs.push_back(&colors.back());
    }
    const double seconds = timed_runs(state, *e, jobs, outputs);
    set_counters(state, vertices * count, lights, 1.0, seconds, true);
    state.counters["us_per_job"] =
        seconds * 1e6 / (static_cast<double>(state.iterations()) * static_cast<double>(count));
}

// ---- the baselines: the plain scalar loop and Mesa ---------------------------

// The largest channel difference between `colors` (4 floats per vertex) and
// the reference's colors of `j`, over the vertices the reference does not
// mark ill-conditioned (a cone edge or a grazing highlight, where float32
// rounding alone can flip a term); `skipped` counts those.
float worst_difference(const fflight::job& j, const float* colors, std::size_t& skipped) {
    fflight::lit_colors expected = fflight::lit_colors::allocate(j.scene, j.mesh.vertex_count);
    std::vector<std::uint8_t> ill;
    fflight::reference_light(j, expected, &ill);
    const float* e = expected.front.as<float>();
    float worst = 0;
    skipped = 0;
    for (std::size_t v = 0; v < j.mesh.vertex_count; ++v) {
        if (ill[v]) {
            ++skipped;
            continue;
        }
        for (int c = 0; c < 4; ++c) {
            const float d = std::fabs(colors[4 * v + c] - e[4 * v + c]);
            worst = std::isnan(d) ? std::numeric_limits<float>::infinity() : std::max(worst, d);
        }
    }
    return worst;
}

// The scalar loop's colors must agree with the reference's (checked once,
// not timed, on 64k vertices x 8 lights of the benchmark scene).
constexpr float SCALAR_TOLERANCE = 1e-4f;
constexpr std::size_t CHECK_VERTICES = std::size_t{64} << 10;

void check_scalar_once() {
    static const bool checked = [] {
        const fflight::job j = fflight::benchmark_job(CHECK_VERTICES, 8);
        std::vector<float> colors(4 * CHECK_VERTICES);
        fflight::bench::scalar_light(j, colors.data());
        std::size_t skipped = 0;
        const float worst = worst_difference(j, colors.data(), skipped);
        std::fprintf(stderr,
                     "scalar loop against the reference, %zu vertices x 8 lights: max difference %.3g "
                     "(tolerance %.0e; %zu ill-conditioned vertices left out)\n",
                     CHECK_VERTICES, static_cast<double>(worst), static_cast<double>(SCALAR_TOLERANCE), skipped);
        if (!(worst <= SCALAR_TOLERANCE))
            throw std::runtime_error("the scalar loop's colors disagree with the reference");
        return true;
    }();
    (void)checked;
}

void BM_scalar(benchmark::State& state) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    check_scalar_once();
    work& w = work_for(vertices, lights);
    float* out = w.out.front.as<float>();
    for (auto _ : state) {
        fflight::bench::scalar_light(w.job, out);
        benchmark::DoNotOptimize(out);
        benchmark::ClobberMemory();
    }
    set_counters(state, vertices, lights, 1.0, 0.0, false);
}

#if FFLIGHT_BENCH_MESA
// Mesa's colors against the reference's, once, on 4096 vertices x 8 lights
// of the benchmark scene: a loose tolerance (Mesa computes in float32 its own
// way; tests/test_mesa.cpp holds the reference to 1e-5 outside its
// known-wrong cases, none of which the benchmark scene has).
constexpr float MESA_TOLERANCE = 1e-3f;
constexpr std::size_t MESA_CHECK_VERTICES = 4096;

fflight::bench::mesa_lighting& mesa() {
    static fflight::bench::mesa_lighting m;
    static const bool checked = [] {
        std::fprintf(stderr, "Mesa: %s\n", m.renderer().c_str());
        const fflight::job j = fflight::benchmark_job(MESA_CHECK_VERTICES, 8);
        m.set_job(j);
        for (bool arrays : {true, false}) {
            std::vector<float> buffer, colors;
            const long used = m.feedback(j, buffer, arrays);
            fflight::bench::mesa_point_colors(buffer, used, colors);
            if (colors.size() != 4 * MESA_CHECK_VERTICES) {
                throw std::runtime_error("Mesa's feedback returned " + std::to_string(colors.size() / 4) +
                                         " points for " + std::to_string(MESA_CHECK_VERTICES) + " vertices");
            }
            std::size_t skipped = 0;
            const float worst = worst_difference(j, colors.data(), skipped);
            std::fprintf(stderr,
                         "Mesa (%s) against the reference, %zu vertices x 8 lights: max difference %.3g "
                         "(tolerance %.0e; %zu ill-conditioned vertices left out)\n",
                         arrays ? "glDrawArrays" : "glBegin/glEnd", MESA_CHECK_VERTICES, static_cast<double>(worst),
                         static_cast<double>(MESA_TOLERANCE), skipped);
            if (!(worst <= MESA_TOLERANCE)) throw std::runtime_error("Mesa's colors disagree with the reference");
        }
        return true;
    }();
    (void)checked;
    return m;
}

// One iteration: glRenderMode(GL_FEEDBACK), all the vertices as GL_POINTS
// (glDrawArrays, or glBegin/glEnd with `immediate`), glRenderMode(GL_RENDER);
// the state set once before. Every vertex must come back as a point (none
// clipped): the floats written are counted each iteration.
void mesa_rows(benchmark::State& state, bool arrays) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    fflight::bench::mesa_lighting* m = nullptr;
    try {
        m = &mesa();
    } catch (const std::runtime_error& e) {
        if (std::string(e.what()).find("OSMesa") == std::string::npos) throw;  // a disagreement: abort
        state.SkipWithError(e.what());
        return;
    }
    work& w = work_for(vertices, lights);
    m->set_job(w.job);
    std::vector<float> buffer;
    const long expected = static_cast<long>(vertices * fflight::bench::mesa_floats_per_point);
    if (m->feedback(w.job, buffer, arrays) < expected) {  // warm, and sizes the buffer
        throw std::runtime_error("Mesa's feedback holds fewer points than vertices (clipped?)");
    }
    long short_runs = 0;
    for (auto _ : state) {
        if (m->feedback(w.job, buffer, arrays) < expected) ++short_runs;
    }
    if (short_runs) throw std::runtime_error("Mesa's feedback held fewer points than vertices (clipped?)");
    set_counters(state, vertices, lights, 1.0, 0.0, false);
}

void BM_mesa(benchmark::State& state) { mesa_rows(state, true); }
void BM_mesa_immediate(benchmark::State& state) { mesa_rows(state, false); }
#endif

// ---- the JSON codec ---------------------------------------------------------

// A JSON job and the JSON response to it, for the codec benchmarks.
struct json_work {
    std::string request;  // as the client sends it, without '\n'
    std::string padded;   // the same, json_padding readable bytes after it
    fflight::response response;
    std::string response_text;
};

json_work& json_work_for(std::size_t vertices, std::size_t lights) {
    static std::map<std::pair<std::size_t, std::size_t>, std::unique_ptr<json_work>> cache;
    auto& w = cache[{vertices, lights}];
    if (!w) {
        w = std::make_unique<json_work>();
        const work& base = work_for(vertices, lights);
        w->request = fflight::encode_json_request("1", base.job);
        if (!w->request.empty() && w->request.back() == '\n') w->request.pop_back();
        w->padded = w->request + std::string(fflight::json_padding, ' ');
        w->response.id = "1";
        w->response.vertices = vertices;
        w->response.colors = fflight::lit_colors::allocate(base.job.scene, vertices);
        fflight::reference_light(base.job, *w->response.colors);
        w->response_text = fflight::encode_json_response(w->response);
    }
    return *w;
}

void set_codec_counters(benchmark::State& state, std::size_t vertices, std::size_t lights, std::size_t bytes) {
    set_counters(state, vertices, lights, 1.0, 0.0, false);
    state.counters["bytes_per_s"] = benchmark::Counter(
        static_cast<double>(state.iterations()) * static_cast<double>(bytes), benchmark::Counter::kIsRate);
}

void BM_json_decode_request(benchmark::State& state) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    json_work& w = json_work_for(vertices, lights);
    const fflight::decode_limits decode_limits;
    const std::string_view text(w.padded.data(), w.request.size());
    {  // warm, as a server's parser is: its buffers sized by an earlier job
        std::string id;
        benchmark::DoNotOptimize(fflight::decode_json_request(text, true, decode_limits, id).job.get());
    }
    for (auto _ : state) {
        std::string id;
        fflight::request r = fflight::decode_json_request(text, true, decode_limits, id);
        benchmark::DoNotOptimize(r.job.get());
    }
    set_codec_counters(state, vertices, lights, w.request.size());
}

void BM_json_encode_response(benchmark::State& state) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    json_work& w = json_work_for(vertices, lights);
    benchmark::DoNotOptimize(fflight::encode_json_response_pooled(w.response).buffer.data());  // warm the pool
    for (auto _ : state) {
        fflight::json_text t = fflight::encode_json_response_pooled(w.response);
        benchmark::DoNotOptimize(t.buffer.data());
    }
    set_codec_counters(state, vertices, lights, w.response_text.size());
}

void BM_json_encode_request(benchmark::State& state) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    json_work& w = json_work_for(vertices, lights);
    const work& base = work_for(vertices, lights);
    for (auto _ : state) {
        std::string t = fflight::encode_json_request("1", base.job);
        benchmark::DoNotOptimize(t.data());
    }
    set_codec_counters(state, vertices, lights, w.request.size());
}

void BM_json_decode_response(benchmark::State& state) {
    const auto vertices = static_cast<std::size_t>(state.range(0)), lights = static_cast<std::size_t>(state.range(1));
    json_work& w = json_work_for(vertices, lights);
    benchmark::DoNotOptimize(fflight::decode_json_response(w.response_text).colors->front.data());  // warm
    for (auto _ : state) {
        fflight::response r = fflight::decode_json_response(w.response_text);
        benchmark::DoNotOptimize(r.colors->front.data());
    }
    set_codec_counters(state, vertices, lights, w.response_text.size());
}

void register_benchmarks() {
    using fn = void (*)(benchmark::State&);
    struct family {
        const char* name;
        fn run;
        bool manual_time;
    };
    const family families[] = {{"BM_reference", BM_reference, false},
                               {"BM_kernel_resident", BM_kernel_resident, true},
                               {"BM_kernel_copy", BM_kernel_copy, true},
                               {"BM_engine_run", BM_engine_run, false}};
    for (const family& f : families) {
        auto* b = benchmark::RegisterBenchmark(f.name, f.run);
        b->Unit(benchmark::kMicrosecond);
        if (f.manual_time) {
            b->UseManualTime();
        } else {
            // Wall time: engine.run's work runs on PoCL's threads (and for the
            // one-thread reference, real time is its CPU time).
            b->UseRealTime();
        }
        for (std::size_t v : sizes) {
            for (std::size_t l : light_counts) {
                if (f.run == BM_reference &&
                    static_cast<double>(v) * static_cast<double>(l) > REFERENCE_MAX_VERTEX_LIGHTS) {
                    continue;
                }
                b->Args({static_cast<long>(v), static_cast<long>(l)});
            }
        }
    }
    // The coherent meshes (issue 19): the scanned-like surface at 64k and 1M
    // vertices and the demo mesh, 8 lights, kernel alone; engine.run on the
    // coherent 1M.
    {
        auto* b = benchmark::RegisterBenchmark("BM_kernel_coherent", BM_kernel_coherent);
        b->Unit(benchmark::kMicrosecond)->UseManualTime();
        for (long v : {long{64} << 10, long{1} << 20}) b->Args({v, 8});
        b = benchmark::RegisterBenchmark("BM_kernel_demo", BM_kernel_demo);
        b->Unit(benchmark::kMicrosecond)->UseManualTime();
        b->Args({static_cast<long>(demo_vertices()), 8});
        b = benchmark::RegisterBenchmark("BM_engine_run_coherent", BM_engine_run_coherent);
        b->Unit(benchmark::kMicrosecond)->UseRealTime();
        b->Args({long{1} << 20, 8});
    }
    // Batches of small jobs (the tail-latency issue): 1k vertices x 8 lights, 1 to 64 jobs a run().
    {
        auto* b = benchmark::RegisterBenchmark("BM_engine_batch", BM_engine_batch);
        b->Unit(benchmark::kMicrosecond)->UseRealTime();
        for (long j : {1, 4, 8, 16, 32, 64}) b->Args({1024, 8, j});
    }
    // The baselines (issue 19): the plain scalar loop and Mesa (glDrawArrays,
    // and glBegin/glEnd), 8 lights, 64k and 1M vertices, wall time.
    {
        std::vector<std::pair<const char*, fn>> baselines = {{"BM_scalar", BM_scalar}};
#if FFLIGHT_BENCH_MESA
        baselines.push_back({"BM_mesa", BM_mesa});
        baselines.push_back({"BM_mesa_immediate", BM_mesa_immediate});
#endif
        for (const auto& [name, run] : baselines) {
            auto* b = benchmark::RegisterBenchmark(name, run);
            // At least 1.5 s a row: a 1M-vertex iteration takes 0.2-0.8 s here,
            // and one iteration on a shared machine is a noisy figure.
            b->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.5);
            for (long v : {long{64} << 10, long{1} << 20}) b->Args({v, 8});
        }
    }
    const std::pair<const char*, fn> codec[] = {{"BM_json_decode_request", BM_json_decode_request},
                                                {"BM_json_encode_response", BM_json_encode_response},
                                                {"BM_json_encode_request", BM_json_encode_request},
                                                {"BM_json_decode_response", BM_json_decode_response}};
    for (const auto& [name, run] : codec) {
        auto* b = benchmark::RegisterBenchmark(name, run);
        b->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);
        for (long v : {long{64} << 10, long{1} << 20}) b->Args({v, 8});
    }
}

bool has_flag(int argc, char** argv, const char* prefix) {
    for (int i = 1; i < argc; ++i) {
        if (std::strncmp(argv[i], prefix, std::strlen(prefix)) == 0) return true;
    }
    return false;
}

}  // namespace

int main(int argc, char** argv) {
    // Our own flag, removed before Google Benchmark sees the arguments.
    double probe_seconds = 0.5;
    std::vector<char*> args;
    for (int i = 0; i < argc; ++i) {
        if (i > 0 && std::strncmp(argv[i], "--probe_seconds=", 16) == 0) {
            probe_seconds = std::atof(argv[i] + 16);
        } else {
            args.push_back(argv[i]);
        }
    }
    int count = static_cast<int>(args.size());
    args.push_back(nullptr);
    // (Initialize removes the flags it knows: look at them first.)
    const bool listing = has_flag(count, args.data(), "--benchmark_list_tests");
    // With a machine-readable format on stdout, our text goes to stderr.
    const bool text_stdout = !has_flag(count, args.data(), "--benchmark_format=json") &&
                             !has_flag(count, args.data(), "--benchmark_format=csv");
    benchmark::Initialize(&count, args.data());
    if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;

    register_benchmarks();
    if (!listing) {
        limits = fflight::bench::measure_machine(probe_seconds > 0 ? probe_seconds : 0.5);
        std::FILE* out = text_stdout ? stdout : stderr;
        std::fprintf(out,
                     "machine limits (measured now, %u threads): peak FMA %.1f GFLOP/s (%s), "
                     "memory %.1f GB/s (triad)\n",
                     limits.threads, limits.fma_gflops, limits.fma_isa.c_str(), limits.memory_gbs);
        std::fprintf(out, "counting %.0f flops per vertex-light and %.0f bytes per vertex (%.0f in, %.0f out)\n",
                     FLOPS_PER_VERTEX_LIGHT, INPUT_BYTES_PER_VERTEX + OUTPUT_BYTES_PER_VERTEX, INPUT_BYTES_PER_VERTEX,
                     OUTPUT_BYTES_PER_VERTEX);
        std::fflush(out);
        auto num = [](double x) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.6g", x);
            return std::string(buf);
        };
        benchmark::AddCustomContext("machine_fma_gflops", num(limits.fma_gflops));
        benchmark::AddCustomContext("machine_memory_gbs", num(limits.memory_gbs));
        benchmark::AddCustomContext("machine_fma_isa", limits.fma_isa);
        benchmark::AddCustomContext("machine_probe_threads", std::to_string(limits.threads));
        benchmark::AddCustomContext("flops_per_vertex_light", num(FLOPS_PER_VERTEX_LIGHT));
        benchmark::AddCustomContext("bytes_per_vertex", num(INPUT_BYTES_PER_VERTEX + OUTPUT_BYTES_PER_VERTEX));
    }
    try {
        benchmark::RunSpecifiedBenchmarks();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fflight_bench: %s\n", e.what());
        benchmark::Shutdown();
        return 1;
    }
    benchmark::Shutdown();
    return 0;
}
