// The per-job preparation for lighting.cl: job and light records laid out as
// kernels/layout.h says, with every per-light constant (normalized
// directions, cosines, directional spot factors) computed once per job.
#pragma once

#include <cstddef>
#include <vector>

#include <glm/glm.hpp>

#include "fflight/scene.hpp"

namespace fflight {

struct kernel_records {
    std::vector<glm::vec4> jobs;    // FFL_JOB_FLOAT4S per job
    std::vector<glm::vec4> lights;  // FFL_LIGHT_FLOAT4S per light, all jobs
    unsigned features = 0;          // FFL_FEATURE_* the jobs need
    // The exponents every record shares, for a variant with them as
    // constants (program_key): the positional spotlights' spot exponent, the
    // front shininess, and the back shininess of two-sided records. An
    // integer in [0, 128], or exponent_unused while no record has one, or
    // exponent_mixed once two differ or one is not an integer.
    static constexpr int exponent_unused = -1, exponent_mixed = -2;
    int spot_exponent = exponent_unused, shininess_front = exponent_unused, shininess_back = exponent_unused;

    // Appends one job (its lights after those already present).
    void append(const scene& s);
    // A scene job's lights once (returns the first one's index), then a
    // record per object (sharing them): the objects' records of a launch.
    std::size_t append_lights(const scene& shared);
    void append_object(const scene& shared, const scene_object& o, std::size_t first_light);
    std::size_t job_count() const;
    void clear();

  private:
    void note_lights(const scene& s);
    void append_record(const scene& s, std::size_t first_light, std::size_t light_count);
};

// The FFL_FEATURE_* bits a scene needs.
unsigned kernel_features(const scene& s);

}  // namespace fflight
