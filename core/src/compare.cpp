#include "fflight/compare.hpp"

#include <cmath>
#include <cstring>

namespace fflight {

std::string color_difference::describe() const {
    if (!mismatch.empty()) return mismatch;
    return "worst difference " + std::to_string(worst) + " at " + output + "[" + std::to_string(vertex) + "]." +
           "rgba"[channel] + ": expected " + std::to_string(expected) + ", got " + std::to_string(actual);
}

color_difference compare(const lit_colors& expected, const lit_colors& actual,
                         const std::vector<std::uint8_t>* ill_conditioned) {
    color_difference d;
    if (expected.vertex_count != actual.vertex_count || expected.format != actual.format) {
        d.mismatch = "different vertex counts or formats (" + std::to_string(expected.vertex_count) + " and " +
                     std::to_string(actual.vertex_count) + ")";
        return d;
    }
    const std::pair<const char*, std::pair<const host_buffer*, const host_buffer*>> outputs[] = {
        {"front", {&expected.front, &actual.front}},
        {"back", {&expected.back, &actual.back}},
        {"front_secondary", {&expected.front_secondary, &actual.front_secondary}},
        {"back_secondary", {&expected.back_secondary, &actual.back_secondary}}};
    const std::size_t n = 4 * expected.vertex_count;
    if (ill_conditioned) {
        for (std::size_t v = 0; v < expected.vertex_count; ++v) d.skipped += (*ill_conditioned)[v] != 0;
    }
    for (const auto& [name, pair] : outputs) {
        const auto [e, a] = pair;
        if (e->empty() != a->empty()) {
            d.mismatch = std::string(name) + " is present in only one of the two";
            return d;
        }
        if (e->empty()) continue;
        for (std::size_t i = 0; i < n; ++i) {
            if (ill_conditioned && (*ill_conditioned)[i / 4]) continue;
            float ev, av, diff;
            if (expected.format == color_format::unorm8) {
                ev = e->as<unsigned char>()[i];
                av = a->as<unsigned char>()[i];
                diff = std::fabs(ev - av);
            } else {
                ev = e->as<float>()[i];
                av = a->as<float>()[i];
                if (std::isnan(ev) || std::isnan(av))
                    diff = INFINITY;
                else if (ev == av)
                    diff = 0.0f;  // equal infinities too
                else if (std::isinf(ev) || std::isinf(av))
                    diff = INFINITY;
                else
                    diff = std::fabs(av - ev) / std::max(1.0f, std::fabs(ev));
            }
            if (diff > d.worst) {
                d.worst = diff;
                d.output = name;
                d.vertex = i / 4;
                d.channel = static_cast<int>(i % 4);
                d.expected = ev;
                d.actual = av;
            }
        }
    }
    return d;
}

lit_colors colors_part(const lit_colors& c, std::size_t first, std::size_t count) {
    lit_colors out;
    out.format = c.format;
    out.vertex_count = count;
    const std::size_t bpv = lit_colors::bytes_per_vertex(c.format);
    const host_buffer* from[] = {&c.front, &c.back, &c.front_secondary, &c.back_secondary};
    host_buffer* to[] = {&out.front, &out.back, &out.front_secondary, &out.back_secondary};
    for (int k = 0; k < 4; ++k) {
        if (from[k]->empty()) continue;
        *to[k] = lit_colors::output_buffer(c.format, count);
        if (count) std::memcpy(to[k]->data(), from[k]->data() + first * bpv, count * bpv);
    }
    return out;
}

}  // namespace fflight
