// job_mix: the lists' parsing and the seeded draw of each job's class.
#include "job_mix.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "command_line.hpp"
#include "fflight/units.hpp"

namespace fflight::client {

namespace {

// splitmix64's finalizer: a well-mixed 64-bit hash (Steele, Lea, Flood 2014).
std::uint64_t mix64(std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

std::vector<std::string> split(const std::string& text, char at) {
    std::vector<std::string> parts;
    std::size_t from = 0;
    for (;;) {
        const std::size_t to = text.find(at, from);
        parts.push_back(text.substr(from, to == std::string::npos ? std::string::npos : to - from));
        if (to == std::string::npos) return parts;
        from = to + 1;
    }
}

}  // namespace

std::vector<weighted_size> parse_weighted_sizes(const std::string& text, const std::string& option,
                                                std::uint64_t at_least) {
    const auto refuse = [&](const std::string& why) {
        throw usage_error("bench: " + option + ": '" + text + "': " + why);
    };
    std::vector<weighted_size> out;
    std::set<std::uint64_t> seen;
    double total = 0;
    for (const std::string& entry : split(text, ',')) {
        const std::size_t colon = entry.find(':');
        const std::string size = entry.substr(0, colon);
        weighted_size w;
        if (size.empty()) refuse("'" + entry + "' is not SIZE or SIZE:WEIGHT");
        if (size[0] == '-') refuse("the size '" + size + "' is negative");
        try {
            w.value = parse_size(size, option);  // k, M, G as --vertices N always read them
        } catch (const std::invalid_argument&) {
            refuse("'" + entry + "' is not SIZE or SIZE:WEIGHT (SIZE a whole number: 1000, 64k, 1M)");
        }
        if (w.value < at_least) refuse("the size " + size + " is below " + std::to_string(at_least));
        if (colon != std::string::npos) {
            const std::string weight = entry.substr(colon + 1);
            std::size_t used = 0;
            double value = 0;
            try {
                value = std::stod(weight, &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (weight.empty() || used != weight.size() || weight.find_first_of(" \t") != std::string::npos)
                refuse("the weight '" + weight + "' of size " + size + " is not a number");
            if (!std::isfinite(value) || !(value > 0))
                refuse("the weight '" + weight + "' of size " + size + " is not a finite number over zero");
            w.weight = value;
        }
        if (!seen.insert(w.value).second) refuse("the size " + size + " is given twice");
        total += w.weight;
        out.push_back(w);
    }
    for (auto& w : out) w.weight /= total;
    return out;
}

std::string to_string(const std::vector<weighted_size>& sizes) {
    if (sizes.size() == 1) return std::to_string(sizes.front().value);
    std::string out;
    for (const auto& s : sizes) {
        char weight[32];
        std::snprintf(weight, sizeof weight, "%.4g", s.weight);
        out += (out.empty() ? "" : ",") + std::to_string(s.value) + ":" + weight;
    }
    return out;
}

job_mix::job_mix(const std::vector<weighted_size>& vertices, const std::vector<weighted_size>& lights,
                 std::uint64_t seed)
    : seed_(seed) {
    double sum = 0;
    for (const auto& v : vertices)
        for (const auto& l : lights) {
            classes_.push_back({v.value, l.value, v.weight * l.weight});
            sum += v.weight * l.weight;
        }
    double running = 0;
    for (auto& c : classes_) {
        c.weight /= sum;
        running += c.weight;
        cumulative_.push_back(running);
    }
    if (!cumulative_.empty()) cumulative_.back() = 1.0;
}

std::uint64_t job_mix::max_vertices() const {
    std::uint64_t m = 0;
    for (const auto& c : classes_) m = std::max(m, c.vertices);
    return m;
}

std::uint64_t job_mix::max_lights() const {
    std::uint64_t m = 0;
    for (const auto& c : classes_) m = std::max(m, c.lights);
    return m;
}

std::size_t job_mix::class_of(std::uint64_t id) const {
    if (classes_.size() <= 1) return 0;
    // 53 random bits: a uniform double in [0, 1).
    const double u = static_cast<double>(mix64(mix64(seed_) ^ id) >> 11) * 0x1.0p-53;
    const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), u);
    return std::min<std::size_t>(static_cast<std::size_t>(it - cumulative_.begin()), classes_.size() - 1);
}

}  // namespace fflight::client
