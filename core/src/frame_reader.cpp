// frame_reader's states: between messages, a JSON line (scanned for its '\n',
// or dropped to it when refused), and a binary frame (header and table, then
// the envelope, read for the id alone when the frame is refused).
#include "fflight/frame_reader.hpp"

#include <algorithm>
#include <cstring>
#include <new>

namespace fflight {
namespace {

bool is_space(char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }

std::uint64_t saturating_add(std::uint64_t a, std::uint64_t b) { return a + b < a ? UINT64_MAX : a + b; }

const unsigned char* bytes(std::string_view b) { return reinterpret_cast<const unsigned char*>(b.data()); }

frame_reader::step need(std::size_t bytes, std::size_t consumed = 0) {
    frame_reader::step s;
    s.what = frame_reader::action::need;
    s.need = bytes;
    s.consumed = consumed;
    return s;
}

frame_reader::step simple(frame_reader::action a) {
    frame_reader::step s;
    s.what = a;
    return s;
}

// A step found after `offset` bytes of the view, as a step of the whole view.
frame_reader::step after(std::size_t offset, frame_reader::step s) {
    s.consumed += offset;
    return s;
}

}  // namespace

std::vector<std::span<std::byte>> binary_request_frame::targets() {
    std::vector<std::span<std::byte>> out;
    // A scene's objects: each from its place (a multiple of pad_vertices).
    std::size_t object = 0, at = 0;
    for (const auto& s : sections) {
        host_buffer& dst = s.kind == binary::section_kind::positions ? mesh.positions
                           : s.kind == binary::section_kind::normals ? mesh.normals
                                                                     : mesh.colors;
        if (!mesh.parts.empty() && s.kind == binary::section_kind::positions && object++ > 0) {
            at += fflight::mesh::padded(mesh.parts[object - 2].vertices);
        }
        const std::size_t floats = s.kind == binary::section_kind::colors ? 4 : 3;
        // check_binary_request sized the mesh for these sections.
        out.emplace_back(dst.data() + at * floats * sizeof(float), static_cast<std::size_t>(s.bytes));
    }
    return out;
}

frame_reader::step frame_reader::next(std::string_view b, bool at_end) {
    switch (state_) {
        case state::idle:
            return start(b, at_end);
        case state::first:
            return classify(b, at_end);
        case state::json:
            return json_line(b, at_end);
        case state::dropping:
            return drop(b, at_end);
        case state::frame_head:
            return frame_head(b, at_end);
        case state::frame_refused:
            return frame_refused(b, at_end);
        case state::frame_envelope:
            return frame_envelope(b, at_end);
        case state::frame_reserved:
            return frame_accept(b);
        case state::done:
            break;
    }
    return simple(action::end);
}

frame_reader::step frame_reader::start(std::string_view b, bool at_end) {
    std::size_t i = 0;
    while (i < b.size() && is_space(b[i])) ++i;
    if (i == b.size()) {
        if (!at_end) return need(1, i);
        state_ = state::done;
        return after(i, simple(action::end));
    }
    state_ = state::first;  // a message has begun (its read timeout runs)
    return after(i, classify(b.substr(i), at_end));
}

frame_reader::step frame_reader::classify(std::string_view b, bool at_end) {
    if (binary::starts_frame(static_cast<unsigned char>(b[0]))) {
        // 'F' could begin garbage on a JSON connection: only the whole magic means binary.
        const std::size_t magic = std::min(binary::magic.size(), limits_.max_message_bytes);
        if (b.size() < magic && !at_end) return need(magic);  // a lone trailing 'F' is read as a line
        if (b.size() >= binary::magic.size() &&
            std::memcmp(b.data(), binary::magic.data(), binary::magic.size()) == 0) {
            state_ = state::frame_head;
            return frame_head(b, at_end);
        }
    }
    state_ = state::json;
    scanned_ = 0;
    return json_line(b, at_end);
}

// ---- JSON lines ---------------------------------------------------------------

frame_reader::step frame_reader::json_line(std::string_view b, bool at_end) {
    const void* nl = std::memchr(b.data() + scanned_, '\n', b.size() - scanned_);
    const std::size_t length = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - b.data()) : b.size();
    scanned_ = length;
    // A line of the limit or more is refused however much of it is buffered
    // at once; its id is read from the same prefix every time.
    if (length >= limits_.max_message_bytes) {
        drop_id_ = leading_id(b.substr(0, limits_.max_message_bytes));
        drop_error_.reset();
        dropped_ = 0;
        state_ = state::dropping;
        return drop(b, at_end);
    }
    if (!nl && !at_end) return need(b.size() + 1);
    state_ = state::idle;
    step s = simple(action::line);
    s.consumed = nl ? length + 1 : length;  // a last line without '\n' is answered too
    s.line = b.substr(0, length > 0 && b[length - 1] == '\r' ? length - 1 : length);
    return s;
}

frame_reader::step frame_reader::drop(std::string_view b, bool at_end) {
    const void* nl = std::memchr(b.data(), '\n', b.size());
    if (!nl) {
        if (at_end) return ended();  // the client is gone before the line's end: nobody to answer
        dropped_ += b.size();
        return need(1, b.size());
    }
    const auto length = static_cast<std::size_t>(static_cast<const char*>(nl) - b.data());
    dropped_ += length;
    state_ = state::idle;
    const error e = drop_error_ ? *drop_error_
                                : error(error_code::too_large, "",
                                        "the line is " + std::to_string(dropped_) + " bytes, over the limit of " +
                                            std::to_string(limits_.max_message_bytes));
    return refuse(wire_encoding::json, drop_id_, e, length + 1, 0);
}

// ---- binary frames --------------------------------------------------------------

frame_reader::step frame_reader::frame_head(std::string_view b, bool at_end) {
    // Any end of the stream inside a frame is a client that vanished mid-request.
    if (b.size() < binary::header_bytes) return at_end ? ended() : need(binary::header_bytes);
    try {
        header_ =
            binary::parse_header(std::span<const unsigned char, binary::header_bytes>(bytes(b), binary::header_bytes));
    } catch (const error& e) {
        // A header we cannot read: the stream cannot be resynchronized.
        state_ = state::done;
        step s = refuse(wire_encoding::binary, "null", e, 0, 0);
        s.last = true;
        return s;
    }
    const std::size_t head = binary::header_bytes + header_.section_count * binary::section_entry_bytes;
    if (b.size() < head) return at_end ? ended() : need(head);
    sections_ = binary::parse_sections(
        std::span<const unsigned char>(bytes(b) + binary::header_bytes, head - binary::header_bytes),
        header_.section_count);
    payload_ = 0;
    for (const auto& s : sections_) payload_ = saturating_add(payload_, s.bytes);
    const std::uint64_t total = saturating_add(head + header_.envelope_bytes, payload_);

    refusal_.reset();
    if (total > limits_.max_message_bytes) {
        refusal_ = error(error_code::too_large, "",
                         "the frame declares " + std::to_string(total) + " bytes, over the limit of " +
                             std::to_string(limits_.max_message_bytes));
    } else {
        try {
            layout_ = check_binary_request(sections_, limits_.decode);
        } catch (const error& e) {
            refusal_ = e;
        }
    }
    b.remove_prefix(head);
    if (!refusal_) {
        state_ = state::frame_envelope;
        return after(head, frame_envelope(b, at_end));
    }
    // Read the envelope for the id when it is small, answer, skip the rest
    // (answered first, a client that reads the answer can stop sending).
    if (header_.envelope_bytes <= limits_.max_id_envelope) {
        state_ = state::frame_refused;
        return after(head, frame_refused(b, at_end));
    }
    state_ = state::idle;
    return refuse(wire_encoding::binary, "null", *refusal_, head, saturating_add(header_.envelope_bytes, payload_));
}

frame_reader::step frame_reader::frame_refused(std::string_view b, bool at_end) {
    if (b.size() < header_.envelope_bytes) return at_end ? ended() : need(header_.envelope_bytes);
    state_ = state::idle;
    return refuse(wire_encoding::binary, peek_id(b.substr(0, header_.envelope_bytes)), *refusal_,
                  header_.envelope_bytes, payload_);
}

frame_reader::step frame_reader::frame_envelope(std::string_view b, bool at_end) {
    if (b.size() < header_.envelope_bytes) return at_end ? ended() : need(header_.envelope_bytes);
    // The mesh's bytes are held (the receive budget) before anything is allocated for them.
    state_ = state::frame_reserved;
    step s = simple(action::reserve);
    s.reserve = payload_;
    return s;
}

frame_reader::step frame_reader::frame_accept(std::string_view b) {
    std::string envelope(b.substr(0, header_.envelope_bytes));
    const std::size_t consumed = envelope.size();
    state_ = state::idle;
    // Without the server's token, the sections are skipped unread.
    try {
        check_token(envelope, limits_.decode);
    } catch (const error& e) {
        return refuse(wire_encoding::binary, peek_id(envelope), e, consumed, payload_);
    }
    step s = simple(action::frame);
    s.consumed = consumed;
    s.encoding = wire_encoding::binary;
    try {
        s.frame.emplace();
        s.frame->mesh = layout_.parts.empty() ? mesh::allocate(layout_.vertices, layout_.colors)
                                              : mesh::allocate_parts(layout_.parts);
    } catch (const std::bad_alloc&) {
        return refuse(wire_encoding::binary, peek_id(envelope),
                      error(error_code::too_large, "", "out of memory for the mesh"), consumed, payload_);
    }
    s.frame->envelope = std::move(envelope);
    s.frame->sections = sections_;
    s.frame->payload_bytes = payload_;
    return s;
}

frame_reader::step frame_reader::cannot_buffer(std::string_view b, const error& busy) {
    switch (state_) {
        case state::json:
            // Dropped to its newline, then answered.
            drop_id_ = leading_id(b);
            drop_error_ = busy;
            dropped_ = b.size();
            state_ = state::dropping;
            return need(1, b.size());
        case state::frame_refused:
            // The frame was refused already: its answer, without the id.
            state_ = state::idle;
            return refuse(wire_encoding::binary, "null", *refusal_, 0,
                          saturating_add(header_.envelope_bytes, payload_));
        case state::frame_envelope:
        case state::frame_reserved: {
            const bool whole = state_ == state::frame_reserved;
            state_ = state::idle;
            return refuse(wire_encoding::binary, whole ? peek_id(b.substr(0, header_.envelope_bytes)) : leading_id(b),
                          busy, 0, saturating_add(header_.envelope_bytes, payload_));
        }
        default:
            break;
    }
    // A header or a table (16 bytes a section) that cannot be buffered: the
    // stream cannot be resynchronized.
    return ended();
}

frame_reader::step frame_reader::ended() {
    state_ = state::done;
    return simple(action::fail);
}

frame_reader::step frame_reader::refuse(wire_encoding encoding, std::string id, const error& e, std::size_t consumed,
                                        std::uint64_t skip) {
    step s = simple(action::refuse);
    s.encoding = encoding;
    s.id = std::move(id);
    s.refusal = e;
    s.consumed = consumed;
    s.skip = skip;
    return s;
}

}  // namespace fflight
