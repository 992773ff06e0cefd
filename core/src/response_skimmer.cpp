// response_skimmer: a JSON answer's envelope kept, its color arrays skipped.
#include "fflight/response_skimmer.hpp"

#include <cstring>

#include "fflight/job_codec.hpp"

namespace fflight {

void response_skimmer::feed(std::string_view piece) {
    const char* p = piece.data();
    const char* const end = p + piece.size();
    while (p < end) {
        if (skipping_) {
            const void* close = std::memchr(p, ']', static_cast<std::size_t>(end - p));
            if (!close) return;
            skipping_ = false;
            p = static_cast<const char*>(close);  // the ']' is kept: "front":[]
        }
        const char c = *p++;
        kept_ += c;
        if (in_string_) {
            if (escaped_) {
                escaped_ = false;
            } else if (c == '\\') {
                escaped_ = true;
            } else if (c == '"') {
                in_string_ = false;
                if (depth_ == 1 || depth_ == 3) key_end_ = kept_.size() - 1;
            }
            continue;
        }
        if (c == '"') {
            in_string_ = true;
            if (depth_ == 1 || depth_ == 3)
                key_begin_ = kept_.size();  // a member of the answer, or of a scene's object
        } else if (c == '{' || c == '[') {
            ++depth_;
            // A '[' opening a top-level member's value follows that member's key
            // (or a scene's object's member: "objects":[{"front":[…]}]).
            if (c == '[' && (depth_ == 2 || depth_ == 4) && at_color_key()) skipping_ = true;
        } else if (c == '}' || c == ']') {
            --depth_;
        }
    }
}

bool response_skimmer::at_color_key() const {
    if (key_end_ < key_begin_) return false;
    const std::string_view key(kept_.data() + key_begin_, key_end_ - key_begin_);
    return key == "front" || key == "back" || key == "front_secondary" || key == "back_secondary";
}

void response_skimmer::reset() {
    kept_.clear();
    depth_ = 0;
    in_string_ = escaped_ = skipping_ = false;
    key_begin_ = key_end_ = 0;
}

response response_skimmer::finish() {
    struct resetter {
        response_skimmer& s;
        ~resetter() { s.reset(); }
    } on_exit{*this};
    // What is left is an envelope whose color arrays are empty: read as a
    // binary answer's, with its (empty) colors given apart.
    return decode_binary_response(kept_, lit_colors{});
}

}  // namespace fflight
