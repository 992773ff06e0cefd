// A small probe of this machine's limits, measured in the same run as the
// benchmarks so that their figures can be read as fractions of them:
//   - peak FMA throughput: 2 threads of independent FMA chains (AVX-512 when
//     the CPU has it, else AVX2+FMA, else scalar), 2 flops per lane per FMA;
//   - memory bandwidth: 2 threads of a STREAM-like triad a[i] = b[i] + s·c[i]
//     over arrays far larger than the caches.
// Each is the best of a few repeats (a shared machine only ever slows a run
// down, so the best is the closest to the limit).
#pragma once

#include <string>

namespace fflight::bench {

struct machine_limits {
    double fma_gflops = 0;  // GFLOP/s, 2 threads, FMA counted as 2 flops per lane
    double memory_gbs = 0;  // GB/s (1e9 bytes), triad, 24 bytes per element (see machine_probe.cpp)
    std::string fma_isa;    // "avx512f", "avx2+fma" or "scalar"
    unsigned threads = 2;
    double triad_mib = 0;  // total size of the triad's three arrays
};

// seconds_per_probe: roughly how long each of the two probes runs (split
// over its repeats), not counting allocating and first touching the arrays.
machine_limits measure_machine(double seconds_per_probe = 0.5);

}  // namespace fflight::bench
