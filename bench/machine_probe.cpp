#include "machine_probe.hpp"

#include <immintrin.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <thread>
#include <vector>

namespace fflight::bench {

namespace {

using clock_type = std::chrono::steady_clock;

constexpr unsigned probe_threads = 2;
constexpr int repeats = 3;

// Results kept observable so the chains are not optimized away.
std::atomic<double> sink{0.0};

// ---- peak FMA --------------------------------------------------------------
//
// 12 independent accumulators: an FMA's latency is 4 cycles and a Zen 4/5
// (or Skylake-X) core issues 2 per cycle, so at least 8 must be in flight;
// 12 leaves slack and still fits the 16 (AVX2) or 32 (AVX-512) registers.
// acc = acc·m + a with m just below 1 stays bounded and normal forever.
// Each call runs `blocks` × 1024 iterations of 12 FMAs.

constexpr int chains = 12;
constexpr long block_iterations = 1024;

__attribute__((target("avx512f"))) double fma_chains_avx512(long blocks) {
    __m512 acc[chains];
    for (int k = 0; k < chains; ++k) acc[k] = _mm512_set1_ps(1.0f + 0.01f * static_cast<float>(k));
    const __m512 m = _mm512_set1_ps(0.9999999f), a = _mm512_set1_ps(1e-7f);
    for (long b = 0; b < blocks; ++b) {
        for (long i = 0; i < block_iterations; ++i) {
#pragma GCC unroll 12
            for (int k = 0; k < chains; ++k) acc[k] = _mm512_fmadd_ps(acc[k], m, a);
        }
    }
    __m512 s = acc[0];
    for (int k = 1; k < chains; ++k) s = _mm512_add_ps(s, acc[k]);
    alignas(64) float lanes[16];  // not _mm512_reduce_add_ps: GCC 12 warns inside it
    _mm512_store_ps(lanes, s);
    double total = 0;
    for (float x : lanes) total += static_cast<double>(x);
    return total;
}

__attribute__((target("avx2,fma"))) double fma_chains_avx2(long blocks) {
    __m256 acc[chains];
    for (int k = 0; k < chains; ++k) acc[k] = _mm256_set1_ps(1.0f + 0.01f * static_cast<float>(k));
    const __m256 m = _mm256_set1_ps(0.9999999f), a = _mm256_set1_ps(1e-7f);
    for (long b = 0; b < blocks; ++b) {
        for (long i = 0; i < block_iterations; ++i) {
#pragma GCC unroll 12
            for (int k = 0; k < chains; ++k) acc[k] = _mm256_fmadd_ps(acc[k], m, a);
        }
    }
    __m256 s = acc[0];
    for (int k = 1; k < chains; ++k) s = _mm256_add_ps(s, acc[k]);
    alignas(32) float lanes[8];
    _mm256_store_ps(lanes, s);
    double total = 0;
    for (float x : lanes) total += static_cast<double>(x);
    return total;
}

// Scalar fallback: a multiply and an add per "FMA", counted as 2 flops.
double fma_chains_scalar(long blocks) {
    float acc[chains];
    for (int k = 0; k < chains; ++k) acc[k] = 1.0f + 0.01f * static_cast<float>(k);
    for (long b = 0; b < blocks; ++b) {
        for (long i = 0; i < block_iterations; ++i) {
            for (int k = 0; k < chains; ++k) acc[k] = acc[k] * 0.9999999f + 1e-7f;
        }
    }
    double total = 0;
    for (float x : acc) total += static_cast<double>(x);
    return total;
}

struct fma_kind {
    const char* isa;
    int lanes;
    double (*run)(long blocks);
};

fma_kind pick_fma() {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) return {"avx512f", 16, fma_chains_avx512};
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return {"avx2+fma", 8, fma_chains_avx2};
    return {"scalar", 1, fma_chains_scalar};
}

// One timed run on `probe_threads` threads of `blocks` blocks each; GFLOP/s.
double fma_run(const fma_kind& kind, long blocks) {
    std::barrier start(probe_threads + 1);
    std::vector<std::thread> threads;
    for (unsigned t = 0; t < probe_threads; ++t) {
        threads.emplace_back([&] {
            start.arrive_and_wait();
            sink.store(sink.load(std::memory_order_relaxed) + kind.run(blocks), std::memory_order_relaxed);
        });
    }
    start.arrive_and_wait();
    const auto t0 = clock_type::now();
    for (auto& t : threads) t.join();
    const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
    const double flops =
        2.0 * kind.lanes * chains * static_cast<double>(block_iterations) * static_cast<double>(blocks) * probe_threads;
    return flops / seconds / 1e9;
}

double measure_fma(const fma_kind& kind, double seconds) {
    // Calibrate the block count on one thread, then size each repeat to
    // seconds / repeats.
    long blocks = 16;
    double elapsed = 0;
    for (;;) {
        const auto t0 = clock_type::now();
        sink.store(sink.load(std::memory_order_relaxed) + kind.run(blocks), std::memory_order_relaxed);
        elapsed = std::chrono::duration<double>(clock_type::now() - t0).count();
        if (elapsed > 0.01) break;
        blocks *= 4;
    }
    const double per_repeat = std::max(0.02, seconds / repeats);
    blocks = std::max(1L, static_cast<long>(static_cast<double>(blocks) * per_repeat / elapsed));
    double best = 0;
    for (int r = 0; r < repeats; ++r) best = std::max(best, fma_run(kind, blocks));
    return best;
}

// ---- memory bandwidth -------------------------------------------------------
//
// STREAM's triad a[i] = b[i] + s·c[i] on doubles, the index range split in
// halves over the 2 threads. Bytes counted as STREAM does: 3 × 8 per element
// (read b and c, write a); the write-allocate read of a's lines that normal
// stores cause is not counted, so the figure is what a kernel reading 2 and
// writing 1 stream sees, not the DRAM's raw traffic (up to 4/3 of it).

constexpr std::size_t triad_array_bytes = std::size_t{256} << 20;  // 256 MiB each, 768 MiB in all
constexpr std::size_t triad_elements = triad_array_bytes / sizeof(double);

struct free_deleter {
    void operator()(double* p) const { std::free(p); }
};
using array_ptr = std::unique_ptr<double[], free_deleter>;

// 2 MiB-aligned and, where the kernel allows, backed by transparent huge
// pages: first touching 768 MiB in 4 KiB pages costs seconds of page faults.
array_ptr allocate_array() {
    constexpr std::size_t huge = std::size_t{2} << 20;
    void* p = std::aligned_alloc(huge, triad_array_bytes);
    if (!p) throw std::bad_alloc();
    (void)madvise(p, triad_array_bytes, MADV_HUGEPAGE);
    return array_ptr(static_cast<double*>(p));
}

// Plain (temporal) stores, as a kernel's would be: no streaming stores.
void triad_scalar(double* __restrict a, const double* __restrict b, const double* __restrict c, double s,
                  std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) a[i] = b[i] + s * c[i];
}

__attribute__((target("avx2,fma"))) void triad_avx2(double* __restrict a, const double* __restrict b,
                                                    const double* __restrict c, double s, std::size_t begin,
                                                    std::size_t end) {
    const __m256d vs = _mm256_set1_pd(s);
    std::size_t i = begin;
    for (; i + 8 <= end; i += 8) {
        _mm256_storeu_pd(a + i, _mm256_fmadd_pd(vs, _mm256_loadu_pd(c + i), _mm256_loadu_pd(b + i)));
        _mm256_storeu_pd(a + i + 4, _mm256_fmadd_pd(vs, _mm256_loadu_pd(c + i + 4), _mm256_loadu_pd(b + i + 4)));
    }
    for (; i < end; ++i) a[i] = b[i] + s * c[i];
}

using triad_fn = void (*)(double*, const double*, const double*, double, std::size_t, std::size_t);

triad_fn pick_triad() {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? triad_avx2 : triad_scalar;
}

double measure_memory(double seconds) {
    array_ptr a = allocate_array(), b = allocate_array(), c = allocate_array();
    const std::size_t half = triad_elements / probe_threads;
    auto range = [&](unsigned t) {
        return std::pair{t * half, t + 1 == probe_threads ? triad_elements : (t + 1) * half};
    };
    // Touched once before timing (each thread its own half: first touch
    // also places the pages).
    {
        std::vector<std::thread> threads;
        for (unsigned t = 0; t < probe_threads; ++t) {
            threads.emplace_back([&, t] {
                const auto [begin, end] = range(t);
                for (std::size_t i = begin; i < end; ++i) {
                    a[i] = 0.0;
                    b[i] = 1.0;
                    c[i] = 2.0;
                }
            });
        }
        for (auto& t : threads) t.join();
    }
    const triad_fn triad = pick_triad();
    const double bytes_per_pass = 3.0 * sizeof(double) * static_cast<double>(triad_elements);

    // One pass to calibrate; each repeat then runs as many passes as fit in
    // seconds / repeats (at least one), and a repeat's rate is its slowest
    // thread's.
    double best = 0;
    int passes = 1;
    for (int r = -1; r < repeats; ++r) {
        std::barrier start(probe_threads + 1);
        std::vector<std::thread> threads;
        for (unsigned t = 0; t < probe_threads; ++t) {
            threads.emplace_back([&, t] {
                const auto [begin, end] = range(t);
                start.arrive_and_wait();
                for (int p = 0; p < passes; ++p) triad(a.get(), b.get(), c.get(), 3.0, begin, end);
            });
        }
        start.arrive_and_wait();
        const auto t0 = clock_type::now();
        for (auto& t : threads) t.join();
        const double elapsed = std::chrono::duration<double>(clock_type::now() - t0).count();
        const double gbs = bytes_per_pass * passes / elapsed / 1e9;
        if (r < 0) {
            passes = std::max(1, static_cast<int>(seconds / repeats / elapsed));
        }
        best = std::max(best, gbs);
    }
    sink.store(sink.load(std::memory_order_relaxed) + a[triad_elements / 3], std::memory_order_relaxed);
    return best;
}

}  // namespace

machine_limits measure_machine(double seconds_per_probe) {
    machine_limits m;
    const fma_kind kind = pick_fma();
    m.fma_isa = kind.isa;
    m.threads = probe_threads;
    m.fma_gflops = measure_fma(kind, seconds_per_probe);
    m.memory_gbs = measure_memory(seconds_per_probe);
    m.triad_mib = 3.0 * static_cast<double>(triad_array_bytes) / (1 << 20);
    return m;
}

}  // namespace fflight::bench
