// fflight bench's live progress: one line on stderr, redrawn four times a
// second while a run goes, only when stderr is a terminal (none when piped,
// nor with --no-progress), erased at the end. The line's text is a pure
// function of the run's figures so far.
#pragma once

#include <cstdint>
#include <string>

namespace fflight::client {

struct bench_progress {
    double elapsed_s = 0;        // since the start, warm-up included
    double total_s = 0;          // the run's planned length (warm-up and measurement); 0: by a count
    std::uint64_t jobs = 0;      // measured, answered ok
    std::uint64_t requests = 0;  // --requests: the jobs to measure; 0: by duration
    double rate = 0;             // jobs/s answered over the last redraw's span
    double p99_ms = 0;           // of the measured jobs so far (corrected); < 0: none yet
    std::uint64_t errors = 0;
    bool warming = false;
};

// "[  3.2/11.0 s] 1234 jobs, 402 jobs/s, p99 1.234 ms, 0 errors" (", warming up" while it does;
// "1234/5000 jobs" with --requests; "p99 -" before the first job).
std::string format_progress(const bench_progress& p);

}  // namespace fflight::client
