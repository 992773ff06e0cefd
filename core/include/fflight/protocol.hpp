// The messages of the protocol as typed values (docs/PROTOCOL.md): what the
// codec decodes requests into and encodes responses from. Nothing here knows
// about sockets or JSON text.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "fflight/compute_backend.hpp"
#include "fflight/dispatcher.hpp"
#include "fflight/error.hpp"
#include "fflight/scene.hpp"

namespace fflight {

inline constexpr int protocol_version = 1;

enum class wire_encoding { json, binary };
// `unknown`: a request refused before its op could be read (too large,
// unparseable, a bad "op"); it names only the op label of the metrics and
// of the log, never a request that runs.
enum class op_kind { light, health, info, stats, unknown };
inline constexpr std::size_t op_kind_count = 5;

std::string_view to_string(op_kind op);

struct request {
    std::string id = "null";  // the request's id as JSON text, echoed verbatim
    op_kind op = op_kind::light;
    std::unique_ptr<fflight::job> job;  // op light only
    // How the job is scheduled (JOB-FORMAT.md "Scheduling a job"): op light only.
    job_priority priority = job_priority::normal;
    std::optional<std::chrono::microseconds> deadline;  // deadline_ms
    // Read whole while the server was ready: a drain that began since
    // (SIGTERM) still runs it.
    bool received_while_ready = false;
    // When the transport read it (the deadline's origin; the handler's
    // start when unset) and who sent it (a connection: its jobs are
    // cancelled when it closes; 0: no one in particular).
    std::optional<std::chrono::steady_clock::time_point> received;
    std::uint64_t owner = 0;
};

struct health_status {
    bool live = true;
    bool ready = false;
    std::string state;  // "starting", "ready", "draining"
};

struct server_info {
    std::string version;
    std::string device;  // "opencl" or "reference"
    std::vector<device_description> devices;
    std::vector<std::pair<std::string, std::uint64_t>> limits;  // name, value
};

// Named counters and gauges of a running server.
struct stats_snapshot {
    std::vector<std::pair<std::string, double>> values;
};

struct response {
    std::string id = "null";
    op_kind op = op_kind::light;
    bool ok = true;
    // !ok:
    error_code code = error_code::internal;
    std::string field;
    std::string message;
    std::uint64_t retry_after_ms = 0;  // busy: when the server expects to take the job (0: no hint)
    // Not an answer but the server's notice on the connection (id null, unavailable): "draining"
    // when its drain begins (docs/PROTOCOL.md, "Graceful shutdown"); empty for an answer.
    std::string notice;
    // ok, by op:
    std::optional<lit_colors> colors;  // light
    std::size_t vertices = 0;          // light
    // A scene's (light with objects): where each object's colors are in
    // `colors`, in object order; empty for a single mesh.
    struct object_span {
        std::size_t first = 0, count = 0;
    };
    std::vector<object_span> objects;
    job_stats stats;
    std::variant<std::monostate, health_status, server_info, stats_snapshot> body;

    static response failure(std::string id, op_kind op, const error& e) {
        response r;
        r.id = std::move(id);
        r.op = op;
        r.ok = false;
        r.code = e.code();
        r.field = e.field();
        r.message = e.what();
        return r;
    }
};

}  // namespace fflight
