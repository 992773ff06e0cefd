// bench_progress: the live line's text.
#include "bench_progress.hpp"

#include <cstdio>

namespace fflight::client {

std::string format_progress(const bench_progress& p) {
    char time[48];
    if (p.total_s > 0)
        std::snprintf(time, sizeof time, "[%5.1f/%.1f s]", p.elapsed_s, p.total_s);
    else
        std::snprintf(time, sizeof time, "[%5.1f s]", p.elapsed_s);
    char jobs[64];
    if (p.requests > 0)
        std::snprintf(jobs, sizeof jobs, "%llu/%llu jobs", static_cast<unsigned long long>(p.jobs),
                      static_cast<unsigned long long>(p.requests));
    else
        std::snprintf(jobs, sizeof jobs, "%llu jobs", static_cast<unsigned long long>(p.jobs));
    char p99[32] = "p99 -";
    if (p.p99_ms >= 0 && p.jobs > 0) std::snprintf(p99, sizeof p99, "p99 %.3f ms", p.p99_ms);
    char line[256];
    std::snprintf(line, sizeof line, "%s%s %s, %.0f jobs/s, %s, %llu error%s", time, p.warming ? " warming up," : "",
                  jobs, p.rate, p99, static_cast<unsigned long long>(p.errors), p.errors == 1 ? "" : "s");
    return line;
}

}  // namespace fflight::client
