#include "fuzz_support.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <type_traits>
#include <vector>

#include "fflight/binary_frame.hpp"
#include "fflight/frame_reader.hpp"
#include "fflight/request_handler.hpp"
#include "fflight/validate.hpp"
#include "record_compare.hpp"

namespace fflight::fuzz {

void assertion_failed(const char* condition, const std::string& detail, const char* file, int line) {
    std::fprintf(stderr, "\n%s:%d: fuzz invariant broken: %s\n  %s\n", file, line, condition, detail.c_str());
    std::fflush(stderr);
    std::abort();
}

const decode_limits& open_limits() {
    static const decode_limits l{max_vertices, max_lights, nullptr};
    return l;
}

const decode_limits& token_limits() {
    static const decode_limits l{max_vertices, max_lights, std::make_shared<const access_token>(std::string(token))};
    return l;
}

namespace {

bool requires_token(const decode_limits& l) { return l.token && l.token->required(); }

std::string describe(const error& e) {
    return std::string(to_string(e.code())) + " field=\"" + e.field() + "\" message=\"" + e.what() + "\"";
}

// ---- comparing requests bit for bit ------------------------------------------

// A vertex array holds its vertices, and its padding after their `used` bytes
// is zero (kernels compute on the padding).
std::string padding_fault(const host_buffer& b, std::size_t used, const char* name) {
    if (b.size() < used) return std::string(name) + ": buffer smaller than its vertices";
    for (std::size_t i = used; i < b.size(); ++i) {
        if (b.data()[i] != std::byte{0}) return std::string(name) + ": padding not zero";
    }
    return "";
}

std::string mesh_padding_fault(const mesh& m) {
    const std::size_t n = m.vertex_count;
    std::string d = padding_fault(m.positions, n * 12, "mesh.positions");
    if (d.empty()) d = padding_fault(m.normals, n * 12, "mesh.normals");
    if (d.empty() && m.has_colors) d = padding_fault(m.colors, n * 16, "mesh.colors");
    return d;
}

// Reads the error response `text` (one JSON line) or binary `head` back and
// compares it with the response it was encoded from.
void check_error_response(const response& sent, const response& got, const char* encoding) {
    const std::string what = std::string(encoding) + " error response: ";
    FUZZ_ASSERT(!got.ok, what + "read back as ok");
    FUZZ_ASSERT(got.id == sent.id, what + "id " + sent.id + " read back as " + got.id);
    FUZZ_ASSERT(got.code == sent.code, what + "code " + std::string(to_string(sent.code)) + " read back as " +
                                           std::string(to_string(got.code)));
    FUZZ_ASSERT(got.field == sent.field, what + "field \"" + sent.field + "\" read back as \"" + got.field + "\"");
    FUZZ_ASSERT(got.message == sent.message,
                what + "message \"" + sent.message + "\" read back as \"" + got.message + "\"");
}

void check_refusal(const outcome& o, const decode_limits& limits) {
    const error& e = *o.refused;
    FUZZ_ASSERT(e.code() == error_code::parse_error || e.code() == error_code::invalid_argument ||
                    e.code() == error_code::too_large ||
                    (e.code() == error_code::unauthorized && requires_token(limits)),
                "a request's decoding may refuse it only as parse_error, invalid_argument, too_large or (a token "
                "required) unauthorized: " +
                    describe(e));
    FUZZ_ASSERT(e.code() != error_code::unauthorized || e.field() == "token",
                "unauthorized names the field token: " + describe(e));
    FUZZ_ASSERT(std::strlen(e.what()) > 0, "an error without a message: " + describe(e));
    FUZZ_ASSERT(e.code() != error_code::parse_error || e.field().empty(),
                "a parse_error names no field: " + describe(e));

    // The answer the server writes, in both encodings, and read back as a client reads it.
    const response sent = request_handler::failure(o.id, e);
    const std::string line = encode_json_response(sent);
    FUZZ_ASSERT(!line.empty() && line.back() == '\n' && line.find('\n') == line.size() - 1,
                "a JSON response is one line: " + line);
    check_error_response(sent, decode_json_response(std::string_view(line).substr(0, line.size() - 1)), "JSON");

    const binary_message m = encode_binary_response(sent);
    FUZZ_ASSERT(m.sections.empty(), "an error frame has no sections");
    FUZZ_ASSERT(m.head.size() >= binary::header_bytes, "an error frame shorter than its header");
    const binary::header h = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(
        reinterpret_cast<const unsigned char*>(m.head.data()), binary::header_bytes));
    FUZZ_ASSERT(h.section_count == 0 && binary::header_bytes + h.envelope_bytes == m.head.size(),
                "an error frame's header does not describe it");
    check_error_response(sent, decode_binary_response(std::string_view(m.head).substr(binary::header_bytes), {}),
                         "binary");
}

void check_light_job(const request& r, const decode_limits& limits) {
    FUZZ_ASSERT(r.job != nullptr, "an accepted light request without its job");
    const job& j = *r.job;
    try {
        validate(j);
    } catch (const error& e) {
        FUZZ_ASSERT(false, "an accepted job fails validation: " + describe(e));
    }
    // (A scene's: its objects' together, not the padding between them.)
    FUZZ_ASSERT(j.object_vertices() <= limits.max_vertices, "more vertices than the limit were accepted");
    FUZZ_ASSERT(j.objects.size() <= limits.max_objects, "more objects than the limit were accepted");
    FUZZ_ASSERT(j.scene.lights.size() <= limits.max_lights, "more lights than the limit were accepted");
    const std::string_view with = requires_token(limits) ? token : std::string_view();
    // A request without an id is answered with id null, but "id":null is not
    // a request's id: re-encode it with another and compare the rest.
    const bool no_id = r.id == "null";
    const std::string id = no_id ? "0" : r.id;
    auto same_but_id = [&](const request& decoded) {
        FUZZ_ASSERT(decoded.id == id, "the id " + id + " read back as " + decoded.id);
        request expected;
        expected.id = decoded.id;
        expected.op = r.op;
        return difference(expected, decoded, r.job.get());
    };
    if (j.is_scene()) {
        // Each object's colors come with its color material; the mesh's with any object's.
        bool any = false;
        for (const scene_object& o : j.objects) {
            FUZZ_ASSERT(o.has_colors == o.color_material.has_value(), "an object's colors without color_material");
            any |= o.has_colors;
        }
        FUZZ_ASSERT(j.mesh.has_colors == any, "a scene's mesh colors without an object's");
    } else {
        FUZZ_ASSERT(j.mesh.has_colors == j.scene.color_material.has_value(), "colors without color_material, or back");
    }
    const std::string padding = mesh_padding_fault(j.mesh);
    FUZZ_ASSERT(padding.empty(), "the decoded mesh: " + padding);

    // JSON: one line that decodes to the same request.
    const std::string text = encode_json_request(id, j, with);
    FUZZ_ASSERT(text.back() == '\n' && text.find('\n') == text.size() - 1, "a JSON request is one line");
    const outcome again = decode_json_line(std::string_view(text).substr(0, text.size() - 1), true, limits);
    FUZZ_ASSERT(again.accepted, "its JSON encoding is refused: " + (again.refused ? describe(*again.refused) : "?"));
    const std::string d = same_but_id(*again.accepted);
    FUZZ_ASSERT(d.empty(), "its JSON encoding decodes differently: " + d);

    // Binary: a frame the server reads whole, decoding to the same request.
    const std::string frame = frame_bytes(encode_binary_request(id, j, with));
    const std::vector<message> read =
        read_stream(std::span(reinterpret_cast<const unsigned char*>(frame.data()), frame.size()), limits);
    FUZZ_ASSERT(read.size() == 1 && !read[0].last && read[0].end == frame.size(),
                "its binary encoding is not read as one frame");
    const outcome* b = &read[0].result;
    if (frame.size() > max_message_bytes) {
        FUZZ_ASSERT(b->refused && b->refused->code() == error_code::too_large,
                    "a frame over max_message_bytes is not too_large");
        FUZZ_ASSERT(b->id == id, "a too_large frame's answer does not echo its id");
        return;
    }
    FUZZ_ASSERT(b->accepted, "its binary encoding is refused: " + (b->refused ? describe(*b->refused) : "?"));
    const std::string bd = same_but_id(*b->accepted);
    FUZZ_ASSERT(bd.empty(), "its binary encoding decodes differently: " + bd);
}

void check_acceptance(const outcome& o, const decode_limits& limits) {
    const request& r = *o.accepted;
    FUZZ_ASSERT(o.id == r.id, "the handler's id " + o.id + " is not the request's " + r.id);
    if (r.op != op_kind::light) {
        FUZZ_ASSERT(r.job == nullptr, "a " + std::string(to_string(r.op)) + " request carries a job");
        const std::string id = r.id == "null" ? "0" : r.id;  // as check_light_job
        const std::string text = encode_simple_request(id, r.op, requires_token(limits) ? token : std::string_view());
        const outcome again = decode_json_line(std::string_view(text).substr(0, text.size() - 1), true, limits);
        FUZZ_ASSERT(again.accepted, "a simple request's encoding is refused");
        FUZZ_ASSERT(again.accepted->id == id && again.accepted->op == r.op && !again.accepted->job,
                    "a simple request's encoding decodes differently");
        return;
    }
    check_light_job(r, limits);
}

}  // namespace

std::string frame_bytes(const binary_message& m) {
    std::string out = m.head;
    for (const auto& s : m.sections) out.append(reinterpret_cast<const char*>(s.data()), s.size());
    return out;
}

outcome decode_json_line(std::string_view line, bool padded, const decode_limits& limits) {
    outcome o;
    // A buffer of exactly the line and its padding, so ASan sees any read past
    // the padding; the padding holds bytes a careless parser would trip on.
    std::vector<char> buffer;
    std::string_view text = line;
    if (padded) {
        buffer.assign(line.begin(), line.end());
        static constexpr char junk[] = "\"}]\\\n0e-{[,:\x80\xff";
        for (std::size_t i = 0; i < json_padding; ++i) buffer.push_back(junk[i % (sizeof junk - 1)]);
        text = std::string_view(buffer.data(), line.size());
    }
    try {
        o.accepted = decode_json_request(text, padded, limits, o.id);
    } catch (const error& e) {
        o.refused = e;
    } catch (const std::bad_alloc&) {  // as request_handler::handle_json
        o.refused = error(error_code::too_large, "", "out of memory while reading the request");
    }
    return o;
}

std::vector<message> read_stream(std::span<const unsigned char> stream, const decode_limits& limits, bool trickle,
                                 std::size_t max_bytes) {
    const std::string_view all(reinterpret_cast<const char*>(stream.data()), stream.size());
    frame_reader reader(frame_limits{max_bytes, id_envelope_limit, limits});
    std::vector<message> out;
    std::size_t at = 0;
    std::size_t shown = trickle ? 0 : all.size();  // what the connection has delivered so far
    for (;;) {
        shown = std::max(shown, at);
        frame_reader::step s = reader.next(all.substr(at, shown - at), shown == all.size());
        at += s.consumed;
        FUZZ_ASSERT(at <= shown, "a step consumed bytes it was not shown");
        message m;
        switch (s.what) {
            case frame_reader::action::need:
                FUZZ_ASSERT(shown < all.size(), "the reader asks for more bytes after the end of the stream");
                FUZZ_ASSERT(s.need > shown - at, "the reader asks for bytes it was shown");
                shown = std::min(all.size(), at + s.need);
                continue;
            case frame_reader::action::reserve:
                continue;
            case frame_reader::action::line:
                m.result = decode_json_line(s.line, true, limits);
                break;
            case frame_reader::action::refuse:
                m.result.refused = *s.refusal;
                m.result.id = s.id;
                m.last = s.last;
                if (s.skip > all.size() - at) return out;  // the stream ends inside what is skipped
                at += static_cast<std::size_t>(s.skip);
                break;
            case frame_reader::action::frame: {
                binary_request_frame f = std::move(*s.frame);
                for (const std::span<std::byte> target : f.targets()) {
                    if (target.size() > all.size() - at) return out;
                    // As session::read_exact (which copies nothing for an empty section:
                    // a mesh of no vertices has no buffers, and memcpy to null is undefined).
                    if (!target.empty()) std::memcpy(target.data(), all.data() + at, target.size());
                    at += target.size();
                }
                try {
                    m.result.accepted = decode_binary_request(f.envelope, std::move(f.mesh), limits, m.result.id);
                } catch (const error& e) {
                    m.result.refused = e;
                }
                break;
            }
            case frame_reader::action::end:
            case frame_reader::action::fail:
                return out;
        }
        m.end = at;
        const bool last = m.last;
        out.push_back(std::move(m));
        if (last) return out;
    }
}

void check(const outcome& o, const decode_limits& limits) {
    FUZZ_ASSERT(o.accepted.has_value() != o.refused.has_value(), "a request neither accepted nor refused, or both");
    if (o.refused) {
        check_refusal(o, limits);
    } else {
        check_acceptance(o, limits);
    }
}

void check_token_agreement(const outcome& open, const outcome& with_token) {
    if (with_token.accepted) {
        FUZZ_ASSERT(open.accepted, "accepted with a token required, refused without: " + describe(*open.refused));
        const std::string d = difference(*open.accepted, *with_token.accepted);
        FUZZ_ASSERT(d.empty(), "a required token changes the request: " + d);
        return;
    }
    const error& e = *with_token.refused;
    if (e.code() == error_code::unauthorized) {
        FUZZ_ASSERT(e.field() == "token", "unauthorized names the field token");
        FUZZ_ASSERT(!open.accepted || open.accepted->op != op_kind::health, "health was refused for want of a token");
        return;
    }
    const std::string d = difference(open, with_token);
    FUZZ_ASSERT(d.empty(), "a required token changes the outcome: " + d);
}

std::string difference(const request& a, const request& b, const job* a_job) {
    // Every field of the request as record_compare visits it, a's job given apart.
    std::string d;
    record_compare::each_field(a, b, [&](std::string_view name, const auto& x, const auto& y) {
        if constexpr (std::is_same_v<std::remove_cvref_t<decltype(x)>, std::unique_ptr<job>>) {
            d = record_compare::difference(a_job, static_cast<const job*>(y.get()), std::string(name));
        } else {
            d = record_compare::difference(x, y, std::string(name));
        }
        return d.empty();
    });
    // Equal arrays: b's padding is a's.
    if (d.empty() && a_job) d = mesh_padding_fault(a_job->mesh);
    return d;
}

std::string difference(const request& a, const request& b) { return difference(a, b, a.job.get()); }

std::string difference(const outcome& a, const outcome& b) {
    if (a.accepted && b.accepted) return difference(*a.accepted, *b.accepted);
    if (a.refused && b.refused) {
        if (a.id != b.id) return "refused with ids " + a.id + " vs " + b.id;
        if (a.refused->code() != b.refused->code() || a.refused->field() != b.refused->field() ||
            std::string_view(a.refused->what()) != b.refused->what()) {
            return "refused as " + describe(*a.refused) + " vs " + describe(*b.refused);
        }
        return "";
    }
    const error& e = a.refused ? *a.refused : *b.refused;
    return std::string("one accepted, the other refused: ") + describe(e);
}

}  // namespace fflight::fuzz
