#include "fflight/compare.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "fflight/reference.hpp"

namespace fflight {

std::string color_difference::describe() const {
    if (!mismatch.empty()) return mismatch;
    return "worst difference " + std::to_string(worst) + " at " + output + "[" + std::to_string(vertex) + "]." +
           "rgba"[channel] + ": expected " + std::to_string(expected) + ", got " + std::to_string(actual);
}

namespace {

// Channel i of one output: 8-bit steps for unorm8, else |a − e| / max(1, |e|)
// (infinite for a NaN or a lone infinity, zero for equal infinities).
float channel_difference(color_format format, const host_buffer& e, const host_buffer& a, std::size_t i, float& ev,
                         float& av) {
    if (format == color_format::unorm8) {
        ev = e.as<unsigned char>()[i];
        av = a.as<unsigned char>()[i];
        return std::fabs(ev - av);
    }
    ev = e.as<float>()[i];
    av = a.as<float>()[i];
    if (std::isnan(ev) || std::isnan(av)) return INFINITY;
    if (ev == av) return 0.0f;
    if (std::isinf(ev) || std::isinf(av)) return INFINITY;
    return std::fabs(av - ev) / std::max(1.0f, std::fabs(ev));
}

}  // namespace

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
            float ev, av;
            const float diff = channel_difference(expected.format, *e, *a, i, ev, av);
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

color_difference compare_to_reference(const job& j, const lit_colors& actual, float tolerance) {
    lit_colors expected = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    reference_light(j, expected);
    return compare_to_reference(j, expected, actual, tolerance);
}

color_difference compare_to_reference(const job& j, const lit_colors& expected, const lit_colors& actual,
                                      float tolerance) {
    // A scene's padding between objects is not lit: left out, not counted.
    std::vector<std::uint8_t> ill(expected.vertex_count, j.is_scene() ? 1 : 0);
    std::size_t padding = 0;
    if (j.is_scene()) {
        for (const scene_object& o : j.objects) {
            const std::size_t end = std::min(o.first + o.vertex_count, ill.size());
            for (std::size_t v = std::min(o.first, end); v < end; ++v) ill[v] = 0;
        }
        padding = static_cast<std::size_t>(std::count(ill.begin(), ill.end(), 1));
    }
    color_difference d = compare(expected, actual, padding ? &ill : nullptr);
    d.skipped = 0;
    if (d.within(tolerance) || !d.mismatch.empty()) return d;
    // The vertices that are off, then those of them float32 cannot decide.
    const host_buffer* outputs[][2] = {{&expected.front, &actual.front},
                                       {&expected.back, &actual.back},
                                       {&expected.front_secondary, &actual.front_secondary},
                                       {&expected.back_secondary, &actual.back_secondary}};
    for (std::size_t v = 0; v < expected.vertex_count; ++v) {
        bool off = false;
        for (const auto& [e, a] : outputs) {
            if (e->empty()) continue;
            for (std::size_t i = 4 * v; i < 4 * v + 4 && !off; ++i) {
                float ev, av;
                off = channel_difference(expected.format, *e, *a, i, ev, av) > tolerance;
            }
        }
        if (off && !ill[v]) ill[v] = reference_ill_conditioned(j, v);
    }
    d = compare(expected, actual, &ill);
    d.skipped -= padding;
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
