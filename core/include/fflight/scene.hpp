// The typed lighting job: everything ../shared/LIGHTING.md names, with
// OpenGL's defaults, and nothing about JSON or OpenCL.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "fflight/host_buffer.hpp"

namespace fflight {

struct material {
    glm::vec4 emission{0.0f, 0.0f, 0.0f, 1.0f};  // e_cm
    glm::vec4 ambient{0.2f, 0.2f, 0.2f, 1.0f};   // a_cm
    glm::vec4 diffuse{0.8f, 0.8f, 0.8f, 1.0f};   // d_cm
    glm::vec4 specular{0.0f, 0.0f, 0.0f, 1.0f};  // s_cm
    float shininess = 0.0f;                      // s_rm, in [0,128]
};

struct light {
    glm::vec4 ambient{0.0f, 0.0f, 0.0f, 1.0f};    // a_cli
    glm::vec4 diffuse{0.0f, 0.0f, 0.0f, 1.0f};    // d_cli (light 0: white)
    glm::vec4 specular{0.0f, 0.0f, 0.0f, 1.0f};   // s_cli (light 0: white)
    glm::vec4 position{0.0f, 0.0f, 1.0f, 0.0f};   // P_pli, eye coordinates; w = 0: directional
    glm::vec3 spot_direction{0.0f, 0.0f, -1.0f};  // s_dli
    float spot_exponent = 0.0f;                   // s_rli, in [0,128]
    float spot_cutoff = 180.0f;                   // c_rli, in [0,90] or 180
    glm::vec3 attenuation{1.0f, 0.0f, 0.0f};      // k_0i, k_1i, k_2i

    // GL's default for light `index`: light 0 has white diffuse and specular.
    static light gl_default(std::size_t index);
};

enum class color_control { single_color, separate_specular_color };

struct light_model {
    glm::vec4 ambient{0.2f, 0.2f, 0.2f, 1.0f};  // a_cs
    bool local_viewer = false;                  // v_bs
    bool two_side = false;                      // t_bs
    fflight::color_control color_control = color_control::single_color;
};

enum class face { front, back, front_and_back };
enum class color_material_mode { emission, ambient, diffuse, specular, ambient_and_diffuse };

struct color_material {
    fflight::face face = face::front_and_back;
    color_material_mode mode = color_material_mode::ambient_and_diffuse;

    bool applies_to(fflight::face f) const { return face == face::front_and_back || face == f; }
};

enum class color_format { float32, unorm8 };

struct output_options {
    bool clamp = true;                            // GL's clamp to [0,1]
    color_format format = color_format::float32;  // unorm8 requires clamp
};

// The state of a job: GL's lighting state, eye-space lights, options.
struct scene {
    glm::mat4 modelview{1.0f};  // M; affine (last row 0,0,0,w with w != 0)
    bool normalize = false;
    bool rescale_normal = false;
    material front;
    material back;
    std::vector<light> lights;
    fflight::light_model light_model;
    std::optional<fflight::color_material> color_material;
    output_options output;

    // Which outputs a job of this scene returns.
    bool has_back() const { return light_model.two_side; }
    bool has_secondary() const { return light_model.color_control == color_control::separate_specular_color; }
};

// Vertex data in structure-of-arrays form: packed xyz positions and normals,
// packed rgba colors (present only with color material). Each array is padded
// with zeros to a multiple of mesh::pad_vertices so kernels may read whole
// vectors past the last vertex.
struct mesh {
    static constexpr std::size_t pad_vertices = 16;

    std::size_t vertex_count = 0;
    bool has_colors = false;  // whether the mesh carries colors (even with 0 vertices)
    host_buffer positions;    // 3 floats per vertex
    host_buffer normals;      // 3 floats per vertex
    host_buffer colors;       // 4 floats per vertex when has_colors

    // A binary request's objects as its sections declared them, in order
    // (empty for a single mesh's sections): each object's vertices and
    // whether it has colors, placed as job::place_objects places them.
    struct part {
        std::size_t vertices = 0;
        bool colors = false;
    };
    std::vector<part> parts;
    static mesh allocate_parts(const std::vector<part>& parts);

    // Buffers sized (and zero-padded) for `vertices` vertices.
    static mesh allocate(std::size_t vertices, bool with_colors);
    static std::size_t padded(std::size_t vertices) {
        return (vertices + pad_vertices - 1) / pad_vertices * pad_vertices;
    }

    float* position_data() { return positions.as<float>(); }
    float* normal_data() { return normals.as<float>(); }
    float* color_data() { return colors.as<float>(); }
    const float* position_data() const { return positions.as<float>(); }
    const float* normal_data() const { return normals.as<float>(); }
    const float* color_data() const { return colors.as<float>(); }
};

// One object of a scene job (JOB-FORMAT.md, "Scenes: many objects in one
// job"): its per-object state, and where its vertices are in the job's mesh.
struct scene_object {
    glm::mat4 modelview{1.0f};
    bool normalize = false;
    bool rescale_normal = false;
    material front;
    material back;
    std::optional<fflight::color_material> color_material;
    std::size_t first = 0;         // its first vertex in job::mesh, a multiple of mesh::pad_vertices
    std::size_t vertex_count = 0;  // its vertices, [first, first + vertex_count)
    bool has_colors = false;       // whether its mesh carried colors

    // `shared` (lights, light model, output) with this object's state: the
    // scene of the single job this object would be. Without the lights when
    // `with_lights` is false (for the kernel records, which share them).
    scene scene_of(const scene& shared, bool with_lights = true) const;
    // The object's own state from a single job's scene.
    static scene_object from(const scene& s);
};

// A job: one mesh under `scene` (`objects` empty), or a scene of objects.
// Then `scene` holds the shared fields (its per-object ones stay GL's
// defaults) and `mesh` the objects' vertices one after another, each object
// starting on a multiple of mesh::pad_vertices (zeros between them), so a
// slice of the job is lit as a single job's slice is, object by object.
struct job {
    fflight::scene scene;
    fflight::mesh mesh;
    std::vector<scene_object> objects;

    bool is_scene() const { return !objects.empty(); }
    // The vertices the objects hold (mesh.vertex_count for a single mesh).
    std::size_t object_vertices() const;
    // Where object vertices `counts` go in a scene's mesh, and the mesh's size.
    static std::size_t place_objects(std::vector<scene_object>& objects);
};

// A scene job of `objects` single jobs under the lights, light model and
// output of `shared` (their own lights and those fields are not used).
job make_scene(const scene& shared, const std::vector<const job*>& objects);
// Object `k` of scene job `j` as the single job it stands for.
job object_job(const job& j, std::size_t k);

// Per-vertex RGBA results, 4 components per vertex, as float32 or unorm8.
struct lit_colors {
    color_format format = color_format::float32;
    std::size_t vertex_count = 0;
    host_buffer front;
    host_buffer back;             // two-sided only
    host_buffer front_secondary;  // separate specular color only
    host_buffer back_secondary;   // both

    // Buffers for the outputs `s` asks for (padded like mesh arrays).
    static lit_colors allocate(const scene& s, std::size_t vertices);
    // One output's buffer: padded, and never empty, even for 0 vertices, since
    // an empty buffer means the output is absent.
    static host_buffer output_buffer(color_format f, std::size_t vertices);
    static std::size_t bytes_per_vertex(color_format f) { return f == color_format::float32 ? 4 * sizeof(float) : 4; }
};

}  // namespace fflight
