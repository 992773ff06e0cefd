#include "fflight/access_token.hpp"

#include <fstream>
#include <iterator>
#include <stdexcept>

namespace fflight {

access_token::access_token(std::string value) : value_(std::move(value)) {
    if (value_.size() < min_length || value_.size() > max_length) {
        throw std::invalid_argument("a token is " + std::to_string(min_length) + " to " + std::to_string(max_length) +
                                    " characters, not " + std::to_string(value_.size()));
    }
    for (std::size_t i = 0; i < value_.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(value_[i]);
        if (c < 0x21 || c > 0x7e) {
            throw std::invalid_argument("a token is printable ASCII without spaces; character " +
                                        std::to_string(i + 1) + " is not");
        }
    }
}

access_token access_token::from_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("token file " + path + ": cannot be read");
    std::string text;
    const std::size_t cap = max_length + 3;  // room to see a line too long, and a CRLF
    char c;
    while (text.size() < cap && in.get(c)) text.push_back(c);
    if (text.size() == cap)
        throw std::runtime_error("token file " + path + ": longer than " + std::to_string(max_length) + " characters");
    if (!text.empty() && text.back() == '\n') text.pop_back();
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.empty()) throw std::runtime_error("token file " + path + ": empty");
    try {
        return access_token(std::move(text));
    } catch (const std::invalid_argument& e) {
        throw std::runtime_error("token file " + path + ": " + e.what());
    }
}

bool access_token::matches(std::string_view given) const {
    // Every byte of the expected token is compared whatever came before;
    // `volatile` keeps the compiler from ending the loop at the first difference.
    volatile unsigned char diff = given.size() == value_.size() ? 0 : 1;
    for (std::size_t i = 0; i < value_.size(); ++i) {
        const unsigned char g = i < given.size() ? static_cast<unsigned char>(given[i]) : 0;
        diff = diff | (g ^ static_cast<unsigned char>(value_[i]));
    }
    return value_.empty() || diff == 0;
}

}  // namespace fflight
