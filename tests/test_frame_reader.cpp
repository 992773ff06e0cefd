// frame_reader on bytes in memory: every step it takes (a JSON line, a binary
// request, a refusal with what it skips, the end, a stream that ends inside
// a message), the refusals' texts and ids, the receive budget's refusals, and
// the same messages whether the bytes come all at once or one at a time.
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "fflight/frame_reader.hpp"
#include "fflight/job_codec.hpp"

using namespace fflight;
using action = frame_reader::action;

namespace {

constexpr std::size_t max_message = 4000;
constexpr std::size_t max_id_envelope = 1500;
const std::string token = "frame-reader-token-0123";

frame_limits limits(bool with_token = false) {
    frame_limits l;
    l.max_message_bytes = max_message;
    l.max_id_envelope = max_id_envelope;
    l.decode.max_vertices = 50;
    l.decode.max_lights = 8;
    if (with_token) l.decode.token = std::make_shared<const access_token>(token);
    return l;
}

job job_of(std::size_t vertices) {
    job j;
    j.scene.lights = {light::gl_default(0)};
    j.mesh = mesh::allocate(vertices, false);
    for (std::size_t i = 0; i < 3 * vertices; ++i) {
        j.mesh.position_data()[i] = 0.25f * static_cast<float>(i);
        j.mesh.normal_data()[i] = i % 3 == 2 ? 1.0f : 0.0f;
    }
    return j;
}

std::string frame_of(std::string_view id, std::size_t vertices, std::string_view with_token = {}) {
    const binary_message m = encode_binary_request(id, job_of(vertices), with_token);
    std::string out = m.head;
    for (const auto& s : m.sections) out.append(reinterpret_cast<const char*>(s.data()), s.size());
    return out;
}

// A frame's header and table as written, with the envelope's length set to `envelope_bytes`.
std::string with_envelope_length(std::string frame, std::uint32_t envelope_bytes) {
    for (int i = 0; i < 4; ++i) frame[8 + i] = static_cast<char>((envelope_bytes >> (8 * i)) & 0xff);
    return frame;
}

// Reads `stream` to its end as a session would, `chunk` bytes delivered at a
// time (0: all at once), and writes down each step that says something: the
// messages, refusals and how the stream ended. `capacity`: the most the
// session may buffer; `holdable`: the most a frame's sections may hold (the
// receive budget).
std::vector<std::string> transcript(const std::string& stream, std::size_t chunk = 0, bool with_token = false,
                                    std::size_t capacity = SIZE_MAX, std::uint64_t holdable = UINT64_MAX) {
    frame_reader reader(limits(with_token));
    std::vector<std::string> out;
    std::size_t at = 0, shown = chunk == 0 ? stream.size() : 0;
    const error busy(error_code::busy, "", "over the budget");
    for (int guard = 0; guard < 1000000; ++guard) {
        shown = std::max(shown, at);
        if (capacity < stream.size() - at) shown = std::min(shown, at + capacity);
        const std::string_view view(stream.data() + at, shown - at);
        frame_reader::step s = reader.next(view, shown == stream.size());
        for (;;) {
            at += s.consumed;
            REQUIRE(at <= shown);
            if (s.what == action::need && s.need > capacity) {
                s = reader.cannot_buffer(std::string_view(stream.data() + at, shown - at), busy);
                continue;
            }
            if (s.what == action::reserve && s.reserve > holdable) {
                out.push_back("reserve " + std::to_string(s.reserve) + " refused");
                s = reader.cannot_buffer(std::string_view(stream.data() + at, shown - at), busy);
                continue;
            }
            break;
        }
        switch (s.what) {
            case action::need:
                REQUIRE(shown < stream.size());
                REQUIRE(s.need > shown - at);
                shown = std::min(stream.size(), chunk == 0 ? stream.size() : std::max(shown + chunk, at + s.need));
                break;
            case action::reserve:
                out.push_back("reserve " + std::to_string(s.reserve));
                break;
            case action::line:
                out.push_back("line " + std::string(s.line));
                break;
            case action::frame: {
                binary_request_frame f = std::move(*s.frame);
                std::string sizes;
                for (const auto& t : f.targets()) {
                    REQUIRE(t.size() <= stream.size() - at);
                    if (!t.empty()) std::memcpy(t.data(), stream.data() + at, t.size());
                    at += t.size();
                    sizes += " " + std::to_string(t.size());
                }
                out.push_back("frame " + peek_id(f.envelope) + " vertices " + std::to_string(f.mesh.vertex_count) +
                              " sections" + sizes);
                break;
            }
            case action::refuse:
                out.push_back(std::string("refuse ") + (s.encoding == wire_encoding::json ? "json " : "binary ") +
                              s.id + " " + std::string(to_string(s.refusal->code())) + " [" + s.refusal->field() +
                              "] " + s.refusal->what() + (s.last ? " (last)" : "") + " skip " + std::to_string(s.skip));
                if (s.last) return out;
                REQUIRE(s.skip <= stream.size() - at);
                at += static_cast<std::size_t>(s.skip);
                break;
            case action::end:
                out.push_back("end");
                return out;
            case action::fail:
                out.push_back("fail");
                return out;
        }
    }
    FAIL("the reader never reached the end of the stream");
    return out;
}

// The transcript, checked to be the same when the bytes trickle in.
std::vector<std::string> read_all(const std::string& stream, bool with_token = false) {
    const auto whole = transcript(stream, 0, with_token);
    for (std::size_t chunk : {1, 7}) {
        INFO("delivered " << chunk << " bytes at a time");
        CHECK(transcript(stream, chunk, with_token) == whole);
    }
    return whole;
}

using lines = std::vector<std::string>;

}  // namespace

TEST_CASE("frame_reader: JSON lines, blank lines and the last line without its newline", "[frame]") {
    CHECK(read_all("") == lines{"end"});
    CHECK(read_all(" \r\n\t\n") == lines{"end"});
    CHECK(read_all("{\"id\":1}\n\n  {\"id\":2}\r\n{\"id\":3}") ==
          lines{"line {\"id\":1}", "line {\"id\":2}", "line {\"id\":3}", "end"});
    // An 'F' that does not start the magic begins a line like any other byte.
    CHECK(read_all("FFL\nF") == lines{"line FFL", "line F", "end"});
    CHECK(read_all("FFLX{}\n") == lines{"line FFLX{}", "end"});
}

TEST_CASE("frame_reader: a message has begun from its first byte, whitespace before it is no message", "[frame]") {
    frame_reader r(limits());
    CHECK(r.next(" \n", false).what == action::need);
    CHECK_FALSE(r.in_message());
    // An 'F' that may begin a frame: the magic is awaited within the message.
    const frame_reader::step f = r.next("F", false);
    CHECK(f.what == action::need);
    CHECK(f.need == 4);
    CHECK(r.in_message());
    CHECK(r.next("FFL", false).need == 4);
    CHECK(r.in_message());
    CHECK(r.next("FFLB", false).need == 16);
    CHECK(r.in_message());
    frame_reader json(limits());
    CHECK(json.next("{\"id\"", false).what == action::need);
    CHECK(json.in_message());
    CHECK(json.next("{\"id\":1}\n", false).what == action::line);
    CHECK_FALSE(json.in_message());
}

TEST_CASE("frame_reader: a line of the limit or more is dropped to its newline and answered too_large", "[frame]") {
    const std::string big = "{\"id\":\"big\",\"pad\":\"" + std::string(max_message, 'x') + "\"}";
    const std::string limit = std::to_string(max_message);
    CHECK(read_all(big + "\n{\"id\":2}\n") ==
          lines{"refuse json \"big\" too_large [] the line is " + std::to_string(big.size()) +
                    " bytes, over the limit of " + limit + " skip 0",
                "line {\"id\":2}", "end"});
    // Exactly the limit is too much; one byte less is a line.
    const std::string at_limit(max_message, ' ');
    CHECK(read_all("[" + at_limit.substr(1) + "\n") ==
          lines{"refuse json null too_large [] the line is " + limit + " bytes, over the limit of " + limit + " skip 0",
                "end"});
    CHECK(read_all("[" + at_limit.substr(2) + "\n").front() == "line [" + at_limit.substr(2));
    // A client gone before the line's end leaves nothing to answer.
    CHECK(read_all(big) == lines{"fail"});
}

TEST_CASE("frame_reader: a binary frame between JSON lines, its sections read into the mesh", "[frame]") {
    const std::string f = frame_of("\"b\"", 5);
    CHECK(read_all("{\"id\":1}\n" + f + "\n" + f + "{\"id\":2}\n") ==
          lines{"line {\"id\":1}", "reserve 120", "frame \"b\" vertices 5 sections 60 60", "reserve 120",
                "frame \"b\" vertices 5 sections 60 60", "line {\"id\":2}", "end"});
    const auto empty = read_all(frame_of("7", 0));
    CHECK(empty == lines{"reserve 0", "frame 7 vertices 0 sections 0 0", "end"});
}

TEST_CASE("frame_reader: a stream that ends inside a frame fails", "[frame]") {
    const std::string f = frame_of("1", 5);
    for (std::size_t cut : {std::size_t{4}, std::size_t{15}, std::size_t{16}, std::size_t{40}, f.size() - 130}) {
        INFO("cut at " << cut);
        CHECK(read_all(f.substr(0, cut)) == lines{"fail"});
    }
}

TEST_CASE("frame_reader: a header it cannot read is answered, and the stream is read no further", "[frame]") {
    std::string f = frame_of("1", 5);
    f[4] = 2;  // version 2
    CHECK(read_all(f + "{\"id\":2}\n") ==
          lines{"refuse binary null parse_error [] binary frame version 2 is not supported (this server speaks "
                "version 1) (last) skip 0"});
    std::string flags = frame_of("1", 5);
    flags[12] = 1;
    CHECK(read_all(flags) == lines{"refuse binary null parse_error [] binary frame flags must be 0 (last) skip 0"});
}

TEST_CASE("frame_reader: a frame over the limits is refused from its table, its id read, the rest skipped", "[frame]") {
    // Over --max-message-bytes: 150 vertices are 3,600 bytes of sections.
    const std::string big = frame_of("\"too big\"", 150);
    CHECK(read_all(big + "{\"id\":2}\n") ==
          lines{"refuse binary \"too big\" too_large [] the frame declares " + std::to_string(big.size()) +
                    " bytes, over the limit of " + std::to_string(max_message) + " skip 3600",
                "line {\"id\":2}", "end"});
    // Within the message limit, over the vertex limit (50).
    const std::string many = frame_of("3", 60);
    const auto r = read_all(many);
    REQUIRE(r.size() == 2);
    CHECK(r[0] == "refuse binary 3 too_large [mesh.positions] 60 vertices is over the limit of 50 skip 1440");
    // An envelope past max_id_envelope is not read for the id: skipped with the sections.
    const std::string huge = with_envelope_length(big, 5000);
    CHECK(read_all(huge.substr(0, 48) + std::string(5000 + 3600, ' ') + "{\"id\":4}\n") ==
          lines{"refuse binary null too_large [] the frame declares " + std::to_string(48 + 5000 + 3600) +
                    " bytes, over the limit of " + std::to_string(max_message) + " skip 8600",
                "line {\"id\":4}", "end"});
}

TEST_CASE("frame_reader: without the server's token the sections are skipped unread", "[frame]") {
    const std::string without = frame_of("1", 5);
    CHECK(read_all(without + "{\"id\":2}\n", true) ==
          lines{"reserve 120",
                "refuse binary 1 unauthorized [token] this server requires a token (fflight --token-file) skip 120",
                "line {\"id\":2}", "end"});
    CHECK(read_all(frame_of("1", 5, token), true) == lines{"reserve 120", "frame 1 vertices 5 sections 60 60", "end"});
}

TEST_CASE("frame_reader: past the receive budget a message is answered busy and skipped", "[frame]") {
    const std::string line = "{\"id\":\"l\",\"pad\":\"" + std::string(500, 'x') + "\"}\n";
    // A buffer of 64 bytes: the line is dropped to its newline.
    for (std::size_t chunk : {0, 1, 64}) {
        CHECK(transcript(line + "{\"id\":2}\n", chunk, false, 64) ==
              lines{"refuse json \"l\" busy [] over the budget skip 0", "line {\"id\":2}", "end"});
    }
    const std::string f = frame_of("\"f\"", 5);
    // The sections cannot be held: busy, the id from the envelope, everything after the table skipped.
    const std::size_t envelope_and_sections = f.size() - 48;
    CHECK(transcript(f + "{\"id\":2}\n", 0, false, SIZE_MAX, 100) ==
          lines{"reserve 120 refused",
                "refuse binary \"f\" busy [] over the budget skip " + std::to_string(envelope_and_sections),
                "line {\"id\":2}", "end"});
    // The envelope cannot be buffered whole: its id from what is (the first
    // 12 bytes of it when they came with the table, none when they did not).
    CHECK(transcript(f + "{\"id\":2}\n", 0, false, 60) ==
          lines{"refuse binary \"f\" busy [] over the budget skip " + std::to_string(envelope_and_sections),
                "line {\"id\":2}", "end"});
    CHECK(transcript(f + "{\"id\":2}\n", 1, false, 60) ==
          lines{"refuse binary null busy [] over the budget skip " + std::to_string(envelope_and_sections),
                "line {\"id\":2}", "end"});
    // Refused already (over the vertex limit), an envelope that cannot be buffered leaves the id unread.
    CHECK(transcript(frame_of("\"v\"", 60) + "{\"id\":2}\n", 0, false, 60).front() ==
          "refuse binary null too_large [mesh.positions] 60 vertices is over the limit of 50 skip " +
              std::to_string(frame_of("\"v\"", 60).size() - 48));
}
