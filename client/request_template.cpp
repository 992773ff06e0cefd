// request_template: a job encoded once, its id patched per request.
#include "request_template.hpp"

#include "fflight/job_codec.hpp"

namespace fflight::client {

request_template request_template::make(const job& j, bool binary, std::string_view token) {
    const std::string placeholder = "\"b" + std::string(id_digits, '0') + "\"";
    request_template t;
    if (binary) {
        binary_message m = encode_binary_request(placeholder, j, token);
        t.head = std::move(m.head);
        t.sections = std::move(m.sections);
    } else {
        t.head = encode_json_request(placeholder, j, token);
    }
    t.id_at = t.head.find(placeholder) + 2;
    t.bytes = t.head.size();
    for (const auto& s : t.sections) t.bytes += s.size();
    return t;
}

void request_template::stamp(std::string& out, std::uint64_t id) const {
    out = head;
    char* p = out.data() + id_at + id_digits;
    for (std::size_t i = 0; i < id_digits; ++i) {
        *--p = static_cast<char>('0' + id % 10);
        id /= 10;
    }
}

std::uint64_t request_template::id_number(std::string_view id_text) {
    // "b000000000123"
    if (id_text.size() != id_digits + 3 || !id_text.starts_with("\"b") || !id_text.ends_with('"')) return UINT64_MAX;
    std::uint64_t id = 0;
    for (std::size_t i = 0; i < id_digits; ++i) {
        const char c = id_text[2 + i];
        if (c < '0' || c > '9') return UINT64_MAX;
        id = id * 10 + static_cast<std::uint64_t>(c - '0');
    }
    return id;
}

}  // namespace fflight::client
