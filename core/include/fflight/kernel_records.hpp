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

    // Appends one job (its lights after those already present).
    void append(const scene& s);
    // A scene job's lights once (returns the first one's index), then a
    // record per object (sharing them): the objects' records of a launch.
    std::size_t append_lights(const scene& shared);
    void append_object(const scene& shared, const scene_object& o, std::size_t first_light);
    std::size_t job_count() const;
    void clear();

  private:
    void append_record(const scene& s, std::size_t first_light, std::size_t light_count);
};

// The FFL_FEATURE_* bits a scene needs.
unsigned kernel_features(const scene& s);

}  // namespace fflight
