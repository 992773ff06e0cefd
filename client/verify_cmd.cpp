// fflight verify: random scenes covering every feature of LIGHTING.md, sent
// to a server and compared with the local CPU reference.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <map>
#include <random>

#include "command_line.hpp"
#include "commands.hpp"
#include "connection.hpp"
#include "fflight/compare.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/random_scene.hpp"
#include "fflight/reference.hpp"
#include "server_limits.hpp"
#include "tls_client.hpp"

namespace fflight::client {

namespace {

std::string describe(const scene& s) {
    std::string d = std::to_string(s.lights.size()) + " lights";
    if (s.light_model.two_side) d += ", two-sided";
    if (s.light_model.local_viewer) d += ", local viewer";
    if (s.has_secondary()) d += ", separate specular";
    if (s.color_material) d += ", color material";
    if (!s.output.clamp) d += ", unclamped";
    if (s.output.format == color_format::unorm8) d += ", unorm8";
    if (s.normalize) d += ", normalize";
    return d;
}

std::string describe(const job& j) {
    if (!j.is_scene()) return describe(j.scene);
    return std::to_string(j.objects.size()) + " objects, " + describe(j.scene);
}

// The answer against the reference: a scene's object by object (the worst of them).
color_difference check(const job& j, const lit_colors& expected, const response& r,
                       const std::vector<std::uint8_t>& ill) {
    if (!j.is_scene()) return compare(expected, *r.colors, &ill);
    color_difference worst;
    for (std::size_t k = 0; k < j.objects.size(); ++k) {
        const scene_object& o = j.objects[k];
        if (r.objects[k].count != o.vertex_count) {
            worst.mismatch = "object " + std::to_string(k) + ": " + std::to_string(r.objects[k].count) +
                             " vertices answered, not " + std::to_string(o.vertex_count);
            return worst;
        }
        const std::vector<std::uint8_t> ill_k(ill.begin() + static_cast<std::ptrdiff_t>(o.first),
                                              ill.begin() + static_cast<std::ptrdiff_t>(o.first + o.vertex_count));
        color_difference d = compare(colors_part(expected, o.first, o.vertex_count),
                                     colors_part(*r.colors, r.objects[k].first, r.objects[k].count), &ill_k);
        const std::size_t skipped = worst.skipped + d.skipped;
        if (!d.mismatch.empty() || d.worst > worst.worst) {
            d.mismatch = d.mismatch.empty() ? "" : "object " + std::to_string(k) + ": " + d.mismatch;
            worst = d;
            if (!d.mismatch.empty()) return worst;
        }
        worst.skipped = skipped;
    }
    return worst;
}

}  // namespace

int verify_command(int argc, char** argv) {
    command_line cl("verify", "[--server HOST:PORT] [--seed N] [--jobs K]",
                    {{"--server", "HOST:PORT", "the fflightd to check", "127.0.0.1:7878"},
                     {"--seed", "N", "the first scene's seed (scene k uses N + k)", "1"},
                     {"--jobs", "K", "how many random scenes", "20"},
                     {"--vertices", "N", "vertices per scene", "2000"},
                     {"--encoding", "json|binary|both", "both: alternate", "both"},
                     {"--objects", "N",
                      "each job a scene of 1 to N objects (the vertices shared among them), checked object by "
                      "object (0: single meshes)",
                      "0"},
                     {"--timeout", "DURATION", "per job", "60"},
                     {"--quiet", "", "only the summary line", ""},
                     token_file_option()});
    cl.set_notes(
        "Before the first scene, verify asks the server's info for its limits: --vertices over its\n"
        "max_vertices (or requests over its max_message_bytes) exit 1 with the server's numbers; the\n"
        "scenes' lights are kept within its max_lights. A server that does not answer info (a token\n"
        "required, an older server) is not checked, with a note.\n"
        "Exit status: 0 when every job was checked and right; 1 when any was wrong or refused, when none\n"
        "was checked, or when the server cannot be reached; 2 for a usage error.\n");
    cl.add_options(tls_option_specs());
    if (!cl.parse(argc, argv, 2)) return 0;
    apply_tls_options(cl);
    const std::uint64_t seed = cl.count("--seed"), jobs = cl.count("--jobs", 1);
    const std::string encoding = cl.get("--encoding");
    if (encoding != "json" && encoding != "binary" && encoding != "both") {
        throw usage_error("verify: --encoding: '" + encoding + "' is not json, binary or both");
    }
    const auto timeout = cl.timeout("--timeout");
    const std::uint64_t vertices_per_job = cl.count("--vertices", 1);
    const std::uint64_t max_objects = cl.count("--objects");
    if (max_objects > decode_limits{}.max_objects) {
        throw usage_error("verify: --objects: at most " + std::to_string(decode_limits{}.max_objects));
    }
    const server_address server = one_server(cl);
    const std::string token = read_token(cl);
    connection c = connection::open(server, std::chrono::seconds(10));
    // The server's limits, before any scene is built: too many vertices is refused with its numbers;
    // the scenes' lights are kept within its limit.
    server_limits limits;
    std::string note;
    if (const auto info = ask_info(c, token, timeout, note))
        limits.merge(*info, server.to_string());
    else
        std::cerr << "fflight verify: limits of " << server.to_string() << " not checked: " << note << "\n";
    const std::string vertices_option = "--vertices " + std::to_string(vertices_per_job);
    limits.check_vertices(vertices_per_job, vertices_option);
    const bool some_json = encoding != "binary";
    limits.check_message_bytes(request_floor_bytes(vertices_per_job, !some_json),
                               vertices_option + " (at least " +
                                   std::to_string(request_floor_bytes(vertices_per_job, !some_json)) +
                                   " bytes a request, " + (some_json ? "json" : "binary") + ")");
    random_scene_options scene_options;
    scene_options.vertices = vertices_per_job;
    scene_options.allow_unorm8 = true;
    if (limits.max_lights) {
        scene_options.max_lights = std::min<std::uint64_t>(scene_options.max_lights, limits.max_lights->value);
        scene_options.min_lights = std::min(scene_options.min_lights, scene_options.max_lights);
    }

    float worst = 0.0f;
    std::size_t vertices = 0, skipped = 0, checked = 0, wrong = 0, misrouted = 0;
    // The jobs the server refused, by error code: how many, and the first one's field and message.
    std::map<std::string, std::pair<std::size_t, std::string>> refused;
    for (std::uint64_t k = 0; k < jobs; ++k) {
        std::mt19937_64 rng(seed + k);
        const job j = max_objects ? random_scene_job(rng, scene_options, 1 + rng() % max_objects)
                                  : random_job(rng, scene_options);
        const bool binary = encoding == "binary" || (encoding == "both" && k % 2 == 1);
        const std::string id = std::to_string(seed + k);
        const auto fits = [&](std::size_t bytes) {
            limits.check_message_bytes(bytes, "job " + std::to_string(k) + "'s request (" + std::to_string(bytes) +
                                                  " bytes, " + (binary ? "binary" : "json") + ")");
        };
        if (binary) {
            const binary_message m = encode_binary_request(id, j, token);
            fits(m.size());
            c.send(m, timeout);
        } else {
            const std::string m = encode_json_request(id, j, token);
            fits(m.size());
            c.send(m, timeout);
        }
        const response r = c.receive(timeout);

        std::vector<std::uint8_t> ill;
        lit_colors expected = lit_colors::allocate(j.scene, j.mesh.vertex_count);
        reference_light(j, expected, &ill);
        const float tolerance = j.scene.output.format == color_format::unorm8 ? 1.0f : color_tolerance;
        std::string verdict;
        if (!r.ok) {
            const std::string why = (r.field.empty() ? "" : r.field + ": ") + r.message;
            verdict = "FAILED: " + std::string(to_string(r.code)) + ": " + why;
            auto& [n, first] = refused[std::string(to_string(r.code))];
            if (n++ == 0) first = why;
        } else if (!r.colors || r.id != id || r.objects.size() != j.objects.size()) {
            verdict = "FAILED: " + (!r.colors    ? std::string("no colors")
                                    : r.id != id ? "response for another id " + r.id
                                                 : std::to_string(r.objects.size()) + " objects answered, not " +
                                                       std::to_string(j.objects.size()));
            ++misrouted;
        } else {
            const color_difference d = check(j, expected, r, ill);
            const bool ok = d.within(tolerance);
            ++checked;
            vertices += j.object_vertices();
            wrong += ok ? 0 : 1;
            if (j.scene.output.format == color_format::float32) worst = std::max(worst, d.worst);
            skipped += d.skipped;
            char buf[64];
            std::snprintf(buf, sizeof buf, "%s worst %.3g", ok ? "ok" : "FAILED:", d.worst);
            verdict = buf + std::string(ok ? "" : " (" + d.describe() + ")");
        }
        if (!cl.has("--quiet")) {
            std::printf("job %llu (seed %llu, %s, %s): %s\n", static_cast<unsigned long long>(k),
                        static_cast<unsigned long long>(seed + k), binary ? "binary" : "json", describe(j).c_str(),
                        verdict.c_str());
        }
    }
    // What failed, in the summary line itself (all that --quiet prints).
    std::string failed;
    const auto add = [&failed](const std::string& what) { failed += (failed.empty() ? "" : "; ") + what; };
    if (wrong > 0) add(std::to_string(wrong) + " with wrong colors");
    // As bench lists the server's errors: "code n: field: message" (the first job's), by code.
    if (!refused.empty()) {
        std::size_t n = 0;
        std::string codes;
        for (const auto& [code, refusal] : refused) {
            n += refusal.first;
            codes += (codes.empty() ? "" : ", ") + code + " " + std::to_string(refusal.first) + ": " + refusal.second;
        }
        add(std::to_string(n) + " refused (" + codes + ")");
    }
    if (misrouted > 0) add(std::to_string(misrouted) + " answered for another id or without colors");
    if (checked == 0) add("no job checked");
    std::printf(
        "verify %s: %llu jobs, %zu checked, %zu vertices checked (%zu ill-conditioned skipped), worst difference %.3g, "
        "tolerance %.0e: %s\n",
        server.to_string().c_str(), static_cast<unsigned long long>(jobs), checked, vertices, skipped, worst,
        static_cast<double>(color_tolerance), failed.empty() ? "PASS" : ("FAIL: " + failed).c_str());
    return failed.empty() ? 0 : 1;
}

}  // namespace fflight::client
