// fflight bench's load loop, in the manner of wrk2 and Triton's
// perf_analyzer. Closed loop (each connection keeps one job in flight) or
// open loop at a rate (job k is due at start + k/R, or at Poisson arrivals
// of mean rate R: arrival_schedule), each job's latency counted from its due
// time, so a stalling server shows instead of hiding behind a slower send
// rate: wrk2's correction of coordinated omission; the uncorrected figure is
// kept too.
//
// One I/O thread, requests encoded once and only their id patched, answers
// read without their colors: the client shares the machine with the server
// and reports its own CPU use.
//
// A connection that fails while there is load to send is reopened, as wrk
// does: its jobs in flight count as errors, it reconnects to the same
// address after a short backoff (through a load balancer that lands on a
// healthy server), and the run keeps its concurrency. The tally counts the
// reconnections. A connection that cannot be opened at the start, or not
// reopened within the timeout, is given up.
//
// A connection on which the server says it is draining (its notice) is not
// a failure: nothing more is sent on it, and once its answers are in (or it
// closes) it is reopened; its jobs answered unavailable, or left unanswered
// at the close, were not computed and are sent again, their latency still
// counted from their due time. Through a balancer, a rolling update of the
// servers behind it then loses no job.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "arrival_schedule.hpp"
#include "connection.hpp"
#include "fflight/report_codec.hpp"
#include "hdr_log.hpp"
#include "histogram.hpp"
#include "request_template.hpp"

namespace fflight::client {

struct load_settings {
    std::vector<server_address> servers;
    bool open_loop = false;
    double rate = 0;
    arrival_schedule::kind arrival = arrival_schedule::kind::constant;  // the open loop's
    std::uint64_t seed = arrival_schedule::default_seed;                // of poisson arrivals
    std::size_t connections = 1;
    double duration_s = 10, warmup_s = 1;
    std::uint64_t warmup_requests = 0;  // > 0: warm up by this many jobs instead of warmup_s
    std::uint64_t requests = 0;         // 0: by duration; else this many jobs measured after the warm-up
    std::chrono::milliseconds timeout{30000};
    double interval_s = 0;                          // > 0: a time series by intervals this long, each a line on stderr
    bool interval_lines = true;                     // false: the time series kept without its lines (--plot's own)
    std::shared_ptr<const tls_client_context> tls;  // TLS (--tls...); nullptr: plain TCP
    std::uint64_t reconnect_every = 0;              // > 0: a new connection after this many jobs on one
    // SIGINT or SIGTERM ends the run early: nothing new is sent, the answers in flight are awaited
    // (up to the timeout), and the tally covers what was measured until then (a second signal
    // kills as usual). Off for a load_generator inside another program's process.
    bool stop_on_signals = false;
};

// One class of a mixed run (job_mix; the only one otherwise): its measured jobs, their latency
// (corrected, ns) and their errors.
struct class_tally {
    std::uint64_t jobs = 0;
    histogram corrected;
    std::map<std::string, std::uint64_t> errors;
    std::uint64_t error_count() const;
};

// What the report is made of.
struct tally {
    histogram corrected, uncorrected;  // nanoseconds
    std::uint64_t jobs = 0, bytes_out = 0, bytes_in = 0;
    std::map<std::string, std::uint64_t> errors;
    std::map<std::string, std::string> error_messages;  // by code: the server's first message (field: text)
    double queue_us = 0, compute_us = 0, batch = 0;     // sums over ok jobs
    std::uint64_t reconnects = 0;                       // connections reopened after one failed
    std::uint64_t planned_reconnects = 0;               // connections reopened by --reconnect-every
    std::uint64_t drained = 0;                          // connections the server said it was draining on, reopened
    std::uint64_t resent = 0;       // jobs sent again after a drain: answered unavailable, or not at all
    bool interrupted = false;       // a signal ended the run early (stop_on_signals)
    histogram handshakes;           // TLS handshake times (ns), every connection
    std::uint64_t warmup_jobs = 0;  // answered ok during the warm-up, not measured
    std::map<std::string, std::uint64_t> warmup_errors;  // failed during the warm-up, not measured
    // The open loop's send lateness (ns) of the measured jobs: from each one's due time to its
    // send (the client's own delays, and a server's that does not take what was sent).
    histogram send_lateness;
    std::uint64_t sent = 0, sent_late = 0;  // late: over late_after
    std::vector<bench_interval> intervals;  // the time series (interval_s), by the answers' arrival
    // By request template: the jobs add up to `jobs`; errors of no job (a connection that never
    // opened, an answer of no job or not fflight's) are in none.
    std::vector<class_tally> classes;
    // Each interval's corrected and uncorrected latency, as HdrHistogram encodes them (--hdr-out).
    std::vector<std::array<packed_histogram, 2>> interval_histograms;

    static constexpr std::chrono::milliseconds late_after{50};
    // Whether the open loop could not keep its rate: over 1% of its jobs sent late.
    bool fell_behind() const { return sent_late * 100 > sent; }

    std::uint64_t error_count() const;
};

class load_generator {
  public:
    load_generator(load_settings s, request_template t);
    // Mixed jobs: job number `id` sends templates[class_of(id)].
    load_generator(load_settings s, std::vector<request_template> templates,
                   std::function<std::size_t(std::uint64_t)> class_of);
    ~load_generator();

    // Runs the load to its end; `live`: a progress line on stderr four times a second (bench_progress).
    tally run(bool live);

    double measured_seconds() const;
    // The client's CPU use over the whole run (warm-up and the wait for the
    // last answers included, as its CPU time is), in cores.
    double cpu_cores() const;

  private:
    class impl;
    std::unique_ptr<impl> impl_;
};

}  // namespace fflight::client
