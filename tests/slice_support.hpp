// Bit-for-bit comparison of lit colors, for the sliced-against-unsliced tests.
#pragma once

#include <cstring>
#include <string>

#include "fflight/scene.hpp"

namespace fflight::test {

// The first vertex whose bytes differ in any output of `a` and `b`, or -1.
inline long first_difference(const lit_colors& a, const lit_colors& b) {
    if (a.format != b.format || a.vertex_count != b.vertex_count) return 0;
    const std::size_t bpv = lit_colors::bytes_per_vertex(a.format);
    const host_buffer* pa[] = {&a.front, &a.back, &a.front_secondary, &a.back_secondary};
    const host_buffer* pb[] = {&b.front, &b.back, &b.front_secondary, &b.back_secondary};
    for (int k = 0; k < 4; ++k) {
        if (pa[k]->empty() != pb[k]->empty()) return 0;
        if (pa[k]->empty()) continue;
        for (std::size_t v = 0; v < a.vertex_count; ++v) {
            if (std::memcmp(pa[k]->data() + v * bpv, pb[k]->data() + v * bpv, bpv) != 0) return static_cast<long>(v);
        }
    }
    return -1;
}

}  // namespace fflight::test
