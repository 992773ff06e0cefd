#include "fflight/request_handler.hpp"

#include <cmath>
#include <memory>
#include <new>

namespace fflight {

request_handler::request_handler(fflight::dispatcher& d, decode_limits limits, server_info info)
    : dispatcher_(d), limits_(limits), info_(std::move(info)) {}

health_status request_handler::health() const {
    const service_state s = state();
    return {true, s == service_state::ready,
            s == service_state::ready      ? "ready"
            : s == service_state::starting ? "starting"
                                           : "draining"};
}

void request_handler::handle_json(std::string_view text, delivery how, reply done) {
    const auto start = std::chrono::steady_clock::now();
    std::string id = "null";
    op_kind op = op_kind::unknown;
    request r;
    try {
        r = decode_json_request(text, how.holding == delivery::text::padded, limits_, id, &op);
    } catch (const error& e) {
        done(failure(id, e, op));
        return;
    } catch (const std::bad_alloc&) {
        done(failure(id, error(error_code::too_large, "", "out of memory while reading the request"), op));
        return;
    }
    r.received_while_ready = how.received == delivery::arrival::while_ready;
    r.received = how.read_at.value_or(start);
    r.owner = how.owner;
    handle(std::move(r), std::move(done));
}

void request_handler::handle_binary(std::string_view envelope, mesh m, reply done, delivery how) {
    const auto start = std::chrono::steady_clock::now();
    std::string id = "null";
    op_kind op = op_kind::unknown;
    request r;
    try {
        r = decode_binary_request(envelope, std::move(m), limits_, id, &op);
    } catch (const error& e) {
        done(failure(id, e, op));
        return;
    } catch (const std::bad_alloc&) {
        done(failure(id, error(error_code::too_large, "", "out of memory while reading the request"), op));
        return;
    }
    r.received_while_ready = how.received == delivery::arrival::while_ready;
    r.received = how.read_at.value_or(start);
    r.owner = how.owner;
    handle(std::move(r), std::move(done));
}

void request_handler::handle(request&& r, reply done) {
    response out;
    out.id = r.id;
    out.op = r.op;
    switch (r.op) {
        case op_kind::health:
            out.body = health();
            break;
        case op_kind::info:
            out.body = info_;
            break;
        case op_kind::stats:
            out.body = stats_source_ ? stats_source_() : stats_snapshot{};
            break;
        case op_kind::light:
            run_light(std::move(r), std::move(done));
            return;
        case op_kind::unknown:  // the decoder never returns it
            done(response::failure(r.id, r.op, error(error_code::internal, "op", "no op to run")));
            return;
    }
    done(std::move(out));
}

void request_handler::run_light(request&& r, reply done) {
    const service_state s = state();
    if (s != service_state::ready && !(s == service_state::draining && r.received_while_ready)) {
        response refused =
            response::failure(r.id, r.op,
                              error(error_code::unavailable, "",
                                    s == service_state::starting ? "the server is starting: not ready yet"
                                                                 : "the server is shutting down"));
        // Not computed, and none will be on this connection: the drain's notice, with the job's id.
        if (s == service_state::draining) refused.notice = "draining";
        done(std::move(refused));
        return;
    }
    auto reply_ptr = std::make_shared<reply>(std::move(done));
    const std::string id = r.id;
    submit_options options;
    options.priority = r.priority;
    options.deadline = r.deadline ? r.deadline : default_deadline_;
    options.received = r.received;
    options.owner = r.owner;
    // A scene's answer names its objects' colors (and counts their vertices, not the padding between them).
    std::vector<response::object_span> objects;
    for (const scene_object& o : r.job->objects) objects.push_back({o.first, o.vertex_count});
    const std::size_t vertices = r.job->object_vertices();
    busy_hint hint;
    const auto admitted = dispatcher_.submit(
        std::move(r.job),
        [id, reply_ptr, objects = std::move(objects), vertices](job_outcome&& o) mutable {
            if (o.error) {
                std::string what = "the computation failed";
                try {
                    std::rethrow_exception(o.error);
                } catch (const std::bad_alloc&) {
                    // Its colors or the device buffers did not fit: the job, not the server, is at fault.
                    (*reply_ptr)(response::failure(
                        id, op_kind::light,
                        error(error_code::too_large, "", "out of memory for this job: split it into smaller jobs")));
                    return;
                } catch (const error& e) {
                    // The dispatcher's own answers: deadline_exceeded, or cancelled.
                    (*reply_ptr)(response::failure(id, op_kind::light, e));
                    return;
                } catch (const std::exception& e) {
                    what += ": ";
                    what += e.what();
                } catch (...) {
                }
                (*reply_ptr)(response::failure(id, op_kind::light, error(error_code::internal, "", what)));
                return;
            }
            response out;
            out.id = id;
            out.op = op_kind::light;
            out.vertices = vertices;
            out.objects = std::move(objects);
            out.colors = std::move(o.colors);
            out.stats = std::move(o.stats);
            (*reply_ptr)(std::move(out));
        },
        options, &hint);
    if (admitted == fflight::dispatcher::admission::busy) {
        const std::string after = std::to_string(hint.retry_after.count());
        std::string why;
        if (hint.why == busy_hint::reason::queue_time) {
            why = "the queued work would take about " + std::to_string(std::llround(hint.queue_seconds * 1e3)) +
                  " ms, over --max-queue-time " + std::to_string(dispatcher_.limits().max_queue_time.count()) + " ms";
        } else {
            why = "the job queue is full (" + std::to_string(dispatcher_.queued_jobs()) + " jobs, " +
                  std::to_string(dispatcher_.pending_vertices()) + " vertices pending)";
        }
        response busy = response::failure(id, op_kind::light,
                                          error(error_code::busy, "", why + ": retry in about " + after + " ms"));
        busy.retry_after_ms = static_cast<std::uint64_t>(hint.retry_after.count());
        (*reply_ptr)(std::move(busy));
    } else if (admitted == fflight::dispatcher::admission::stopped) {
        response refused =
            response::failure(id, op_kind::light, error(error_code::unavailable, "", "the server is shutting down"));
        refused.notice = "draining";
        (*reply_ptr)(std::move(refused));
    }
}

}  // namespace fflight
