// A JSON response read in pieces without its colors: the load tester's view
// of an answer (id, ok, error, stats). The color arrays' contents are
// skipped as they stream past, neither stored nor parsed; the rest is
// decoded as decode_json_response would.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "fflight/protocol.hpp"

namespace fflight {

class response_skimmer {
  public:
    // The next piece of the line, in order ('\n' excluded): any split.
    void feed(std::string_view piece);

    // The line fed so far as decode_json_response reads it, but with its
    // colors empty (vertex_count 0); throws what that throws. The skimmer is
    // ready for the next line afterwards, even when it throws.
    response finish();

    // The bytes kept so far (the line but for the color arrays' contents).
    std::size_t kept() const { return kept_.size(); }

  private:
    bool at_color_key() const;
    void reset();

    std::string kept_;
    int depth_ = 0;
    bool in_string_ = false, escaped_ = false;
    // Inside a top-level color array: the numbers up to its ']' are dropped
    // (an answer's color arrays hold numbers only).
    bool skipping_ = false;
    std::size_t key_begin_ = 0, key_end_ = 0;  // the last top-level string, in kept_
};

}  // namespace fflight
