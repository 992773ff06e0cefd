// fflight bench's mixed jobs: --vertices and --lights as sizes with weights
// ("1000:0.9,1000000:0.1"; a plain number is a single size), and the draw of
// each job's class (its vertices x lights) from them. The draw is a pure
// function of the seed and the job's id, so a run's mix is the same whatever
// order its connections send in, and the same for the same --seed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace fflight::client {

// One size of a list and its weight, normalized (the weights of a list add up to 1).
struct weighted_size {
    std::uint64_t value = 0;
    double weight = 1;
};

// Parses SIZE[:WEIGHT][,SIZE[:WEIGHT]...] of `option` (an entry without a weight weighs 1; the
// weights are then normalized). Throws usage_error naming `option` for bad syntax, a size below
// `at_least`, a weight that is not a finite number over zero, or a size given twice.
std::vector<weighted_size> parse_weighted_sizes(const std::string& text, const std::string& option,
                                                std::uint64_t at_least);

// The list as SIZE:WEIGHT,... with the normalized weights ("1000" for a single size).
std::string to_string(const std::vector<weighted_size>& sizes);

// One class of jobs: a number of vertices and of lights, and its share of the jobs.
struct job_class {
    std::uint64_t vertices = 0, lights = 0;
    double weight = 1;
};

class job_mix {
  public:
    // Every pair of a vertex count and a light count, vertices first, weighted by the product of
    // their weights (the two drawn independently).
    job_mix(const std::vector<weighted_size>& vertices, const std::vector<weighted_size>& lights,
            std::uint64_t seed = 1);

    const std::vector<job_class>& classes() const { return classes_; }
    bool mixed() const { return classes_.size() > 1; }
    std::uint64_t max_vertices() const;
    std::uint64_t max_lights() const;

    // The class (an index into classes()) of job number `id`: a draw from the weights by a
    // uniform number that is a hash of the seed and the id.
    std::size_t class_of(std::uint64_t id) const;

  private:
    std::vector<job_class> classes_;
    std::vector<double> cumulative_;  // of the weights; the last is 1
    std::uint64_t seed_;
};

}  // namespace fflight::client
