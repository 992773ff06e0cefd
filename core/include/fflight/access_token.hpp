// The optional shared secret of a server (fflightd --token-file): when one is
// set, every request but `health` must carry it as its "token" member, or it
// is answered `unauthorized` before any of its work is done.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace fflight {

class access_token {
  public:
    static constexpr std::size_t min_length = 16;
    static constexpr std::size_t max_length = 1024;

    access_token() = default;  // none: every request is let in
    // Throws std::invalid_argument naming the problem (length, characters).
    explicit access_token(std::string value);

    // Reads a token file: the token on its first line, a final newline
    // allowed. Throws std::runtime_error naming the file and the problem.
    static access_token from_file(const std::string& path);

    bool required() const { return !value_.empty(); }
    const std::string& value() const { return value_; }

    // In time that depends on the expected token's length only, never on how
    // much of `given` matches it.
    bool matches(std::string_view given) const;

  private:
    std::string value_;
};

}  // namespace fflight
