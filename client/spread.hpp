// One big mesh lit by several servers at once: the job cut into chunks of
// consecutive vertices, each chunk a job of its own (the same scene, the
// chunk's vertices), sent over every server's connections at once and put
// back in order. Per-vertex lighting depends on nothing but the vertex and
// the scene, so the colors equal those of the whole mesh lit on one server,
// bit for bit. When a server fails mid-way (its connection breaks, or it
// answers unavailable) its chunk in flight goes back to the queue for any
// server, and it reconnects until it has failed for the retry window, then
// is dropped; a busy answer is retried.
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "connection.hpp"
#include "fflight/scene.hpp"

namespace fflight::client {

struct spread_options {
    std::vector<server_address> servers;     // a balancer's address works as one server
    std::size_t chunk_vertices = 262144;     // > 0
    std::size_t connections_per_server = 2;  // each with one chunk in flight
    bool binary = true;
    std::string token;
    std::chrono::milliseconds timeout{300000};  // one chunk's exchange
    std::chrono::milliseconds connect_timeout{10000};
    // How long a server may keep failing (connections that break or cannot open, `unavailable`
    // answers) before it is dropped; meanwhile its worker reconnects with a growing pause (a
    // balancer sends it to another replica; a restarted server takes it back).
    std::chrono::milliseconds retry_window{10000};
};

// What one server did.
struct spread_server_report {
    std::string server;        // HOST:PORT
    std::size_t chunks = 0;    // answered ok by it
    std::size_t vertices = 0;  // in those chunks
    std::size_t busy = 0;      // busy answers, retried
    std::size_t failures = 0;  // connections that broke or did not open, unavailable answers
    std::string failure;       // the last one's reason
    bool failed = false;       // dropped: it kept failing for the retry window
    std::size_t resent = 0;    // its chunks in flight when a connection broke, sent again
};

struct spread_report {
    std::size_t chunks = 0;
    std::size_t chunk_vertices = 0;
    std::vector<spread_server_report> servers;
    std::size_t resent() const;
};

// Progress: chunks and vertices done so far, and each server's chunks in flight (for a progress bar,
// and for tests that stop a server while it holds work). Called from the worker threads, one call
// at a time.
struct spread_progress {
    std::size_t chunks_done = 0, chunks = 0;
    std::size_t vertices_done = 0, vertices = 0;
    std::vector<std::size_t> in_flight;  // by server, in spread_options::servers' order
};
using spread_observer = std::function<void(const spread_progress&)>;

// The first vertex and the vertex count of chunk k of a job of `vertices` vertices.
struct chunk_range {
    std::size_t first = 0, count = 0;
};
std::vector<chunk_range> chunk_ranges(std::size_t vertices, std::size_t chunk_vertices);

// The job of vertices [first, first + count) of `whole`: its scene, and those vertices' arrays.
job chunk_job(const job& whole, chunk_range range);

// Lights `whole` over the servers and returns the colors of all its vertices. Throws
// std::runtime_error when a chunk is refused for what it is (an invalid job: every server would
// refuse it) or when every server has failed, naming them and why.
lit_colors light_spread(const job& whole, const spread_options& options, spread_report& report,
                        const spread_observer& observer = {});

}  // namespace fflight::client
