// fflight_probe: prints this machine's limits (peak FMA GFLOP/s on 2
// threads, triad memory bandwidth on 2 threads), as text or with --json.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "machine_probe.hpp"

int main(int argc, char** argv) {
    bool json = false;
    double seconds = 0.5;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        if (arg == "--json") {
            json = true;
        } else if (arg.rfind("--seconds=", 0) == 0) {
            seconds = std::atof(arg.c_str() + std::strlen("--seconds="));
        } else if (arg == "--seconds" && i + 1 < argc) {
            seconds = std::atof(argv[++i]);
        } else {
            std::fprintf(stderr,
                         "usage: fflight_probe [--json] [--seconds S]\n"
                         "  measures peak FMA throughput and memory bandwidth on 2 threads;\n"
                         "  S: roughly how long each probe runs (default 0.5)\n");
            return arg == "--help" || arg == "-h" ? 0 : 2;
        }
    }
    if (!(seconds > 0)) seconds = 0.5;
    try {
        const fflight::bench::machine_limits m = fflight::bench::measure_machine(seconds);
        if (json) {
            std::printf(
                "{\n  \"fma_gflops\": %.3f,\n  \"memory_gbs\": %.3f,\n  \"fma_isa\": \"%s\",\n  "
                "\"threads\": %u,\n"
                "  \"triad_mib\": %.0f\n}\n",
                m.fma_gflops, m.memory_gbs, m.fma_isa.c_str(), m.threads, m.triad_mib);
        } else {
            std::printf("peak FMA:         %.1f GFLOP/s (%u threads, %s, FMA = 2 flops per lane)\n", m.fma_gflops,
                        m.threads, m.fma_isa.c_str());
            std::printf(
                "memory bandwidth: %.1f GB/s (%u threads, triad over %.0f MiB, 24 bytes per "
                "element)\n",
                m.memory_gbs, m.threads, m.triad_mib);
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fflight_probe: %s\n", e.what());
        return 1;
    }
    return 0;
}
