// run_stdio: frame_reader's steps on standard input, the requests handed to the
// handler, the answers written in request order by ordered_output.
#include "stdio_session.hpp"

#include <chrono>

#include "fflight/frame_reader.hpp"
#include "metrics.hpp"
#include "ordered_output.hpp"
#include "session.hpp"
#include "stdin_buffer.hpp"

namespace fflight::server {

int run_stdio(request_handler& handler, const config& c) {
    // The same counters as the TCP server's, for the `stats` op.
    metrics counters;
    attach_metrics(counters, handler);
    stdin_buffer in(counters);
    ordered_output out(counters, c.max_in_flight);
    frame_reader reader(message_limits(c, handler));

    auto reply = [&out](std::uint64_t seq, wire_encoding encoding) {
        return [&out, seq, encoding, received = std::chrono::steady_clock::now()](response&& r) {
            out.answer(seq, encoding, std::move(r), received);
        };
    };
    for (bool more = true; more;) {
        frame_reader::step s = reader.next(in.unread(), in.at_end());
        in.consume(s.consumed);
        switch (s.what) {
            case frame_reader::action::need:
                in.fill(s.need);
                break;
            case frame_reader::action::reserve:
                break;  // no receive budget here: one client, and --max-in-flight
            case frame_reader::action::line:
                handler.handle_json(s.line, {delivery::text::plain}, reply(out.admit(), wire_encoding::json));
                break;
            case frame_reader::action::frame: {
                binary_request_frame f = std::move(*s.frame);
                for (const auto& target : f.targets()) more = more && in.take(target);
                if (more)
                    handler.handle_binary(f.envelope, std::move(f.mesh), reply(out.admit(), wire_encoding::binary));
                break;
            }
            case frame_reader::action::refuse:
                reply(out.admit(), s.encoding)(request_handler::failure(s.id, *s.refusal));
                more = !s.last && in.skip(s.skip);
                break;
            case frame_reader::action::end:
            case frame_reader::action::fail:
                more = false;
                break;
        }
    }
    out.wait_until_done();
    handler.set_stats_source({});  // `counters` goes out of scope
    return 0;
}

}  // namespace fflight::server
