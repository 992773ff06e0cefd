// Reading a request's id from a prefix of its text: for a line refused before
// it is read whole (over --max-message-bytes, or past the receive budget), so
// that its answer still names its request.
#include <cstring>
#include <string>
#include <string_view>

#include "fflight/job_codec.hpp"

namespace fflight {

std::string leading_id(std::string_view text) {
    std::size_t i = 0;
    auto ws = [&] {
        while (i < text.size() && (text[i] == ' ' || text[i] == '\t' || text[i] == '\r')) ++i;
    };
    auto expect = [&](std::string_view s) {
        ws();
        if (text.substr(i, s.size()) != s) return false;
        i += s.size();
        return true;
    };
    if (!expect("{") || !expect("\"id\"") || !expect(":")) return "null";
    ws();
    const std::size_t from = i;
    if (i < text.size() && text[i] == '"') {
        for (++i; i < text.size() && text[i] != '"'; ++i) {
            if (text[i] == '\\') ++i;
        }
        if (i >= text.size() || i - from > 1024) return "null";
        ++i;
    } else {
        while (i < text.size() && i - from <= 64 && std::strchr("+-.0123456789eE", text[i]) != nullptr) ++i;
    }
    // The id must be followed by something: a number cut at the end of the prefix may go on.
    if (i == from || i >= text.size()) return "null";
    return peek_id("{\"id\":" + std::string(text.substr(from, i - from)) + "}");
}

}  // namespace fflight
