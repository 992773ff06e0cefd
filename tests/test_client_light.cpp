// fflight health and fflight light as child processes of the real `fflight` binary ($FFLIGHT)
// against a real fflightd ($FFLIGHTD) started by the test: the demo mesh, an OBJ file, a scene file.
#include "client_test_support.hpp"

// ---- the subcommands against a real server -------------------------------------------------

TEST_CASE("fflight health: 0 when ready, 2 when nothing listens", "[client]") {
    server_process s = server_process::start();
    const run_result ready = run_fflight({"health", "--server", s.address().to_string()});
    INFO(ready);
    CHECK(ready.status == 0);
    CHECK(contains(ready.out, "ready"));

    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    const run_result down = run_fflight({"health", "--server", nowhere, "--timeout", "2"});
    INFO(down);
    CHECK(down.status == 2);
    CHECK(contains(down.out, nowhere));
    CHECK(contains(down.out, "unreachable"));
}

TEST_CASE("fflight light: the demo mesh and an OBJ file, read back as PLY, with a PNG", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    const std::string server = s.address().to_string();

    SECTION("the demo mesh") {
        const run_result r =
            run_fflight({"light", "--server", server, "-o", dir.file("demo.ply"), "--png", dir.file("demo.png")});
        INFO(r);
        REQUIRE(r.status == 0);
        CHECK(contains(r.out, "the demo mesh"));
        const std::size_t vertices = client::demo_mesh().vertex_count();
        check_lit_ply(client::read_ply(dir.file("demo.ply")), vertices);
        CHECK(has_png_signature(dir.file("demo.png")));
    }
    SECTION("an OBJ file, in both encodings") {
        write_file(dir.file("cube.obj"), cube_obj());
        const client::triangle_mesh input = client::load_mesh(dir.file("cube.obj"));
        REQUIRE(input.vertex_count() >= 8);
        for (const std::string encoding : {"json", "binary"}) {
            const std::string ply = dir.file("cube-" + encoding + ".ply");
            const std::string png = dir.file("cube-" + encoding + ".png");
            const run_result r = run_fflight(
                {"light", dir.file("cube.obj"), "--server", server, "--encoding", encoding, "-o", ply, "--png", png});
            INFO(r);
            REQUIRE(r.status == 0);
            const client::triangle_mesh lit = client::read_ply(ply);
            check_lit_ply(lit, input.vertex_count());
            CHECK(lit.indices == input.indices);
            CHECK(has_png_signature(png));
        }
    }
}

TEST_CASE("fflight light --scene: one red directional light and no ambient light", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    write_file(dir.file("red.json"),
               R"({"lights": [{"ambient": [0, 0, 0, 1], "diffuse": [1, 0, 0, 1],
                               "specular": [0, 0, 0, 1], "position": [0, 0.6, 0.8, 0]}],
                   "light_model": {"ambient": [0, 0, 0, 1]}})");
    const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("red.json"), "--server",
                                      s.address().to_string(), "-o", dir.file("red.ply")});
    INFO(r);
    REQUIRE(r.status == 0);
    CHECK(contains(r.out, "1 lights"));
    const client::triangle_mesh lit = client::read_ply(dir.file("red.ply"));
    check_lit_ply(lit, client::load_mesh(dir.file("cube.obj")).vertex_count());
    float red = 0.0f;
    bool green_or_blue = false;
    for (const auto& c : lit.colors) {
        red = std::max(red, c.r);
        green_or_blue |= c.g != 0.0f || c.b != 0.0f;
    }
    CHECK_FALSE(green_or_blue);
    // The +z face: diffuse 0.8 × n·l 0.8.
    CHECK(red == Approx(std::round(0.64f * 255.0f) / 255.0f));
}

float max_abs(const glm::vec4& d) { return std::max({std::abs(d.r), std::abs(d.g), std::abs(d.b), std::abs(d.a)}); }

// The CPU reference's colors of `mesh` lit by `s`: the array `which` of fflight light --colors,
// 4 floats per vertex.
std::vector<glm::vec4> reference_colors(const client::triangle_mesh& mesh, const scene& s, const std::string& which) {
    scene plain = s;
    plain.output.format = color_format::float32;
    const job j = client::make_job(mesh, plain);
    lit_colors out = lit_colors::allocate(j.scene, j.mesh.vertex_count);
    reference_light(j, out);
    REQUIRE_FALSE(out.front_secondary.empty());
    std::vector<glm::vec4> colors(mesh.vertex_count());
    for (std::size_t v = 0; v < colors.size(); ++v) {
        const float* p = out.front.as<float>() + 4 * v;
        const float* q = out.front_secondary.as<float>() + 4 * v;
        const glm::vec4 primary(p[0], p[1], p[2], p[3]), secondary(q[0], q[1], q[2], 1.0f);
        if (which == "primary") colors[v] = primary;
        if (which == "secondary") colors[v] = secondary;
        if (which == "sum") colors[v] = glm::clamp(primary + glm::vec4(glm::vec3(secondary), 0.0f), 0.0f, 1.0f);
    }
    return colors;
}

TEST_CASE("fflight light: separate specular color writes primary + secondary, or the array asked for", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    const client::triangle_mesh mesh = client::load_mesh(dir.file("cube.obj"));
    for (const std::string format : {"float32", "unorm8"}) {
        // A white highlight on a red face: the sum saturates red and brightens green and blue.
        const std::string text = R"({"lights": [{"specular": [1, 1, 1, 1], "position": [0, 0.6, 0.8, 0]}],
            "material": {"front": {"diffuse": [0.7, 0.1, 0.1, 1], "specular": [0.9, 0.9, 0.9, 1],
                                   "shininess": 8}},
            "light_model": {"color_control": "separate_specular_color"},
            "output": {"format": ")" +
                                 format + R"("}})";
        write_file(dir.file("spec.json"), text);
        const scene sc = decode_scene(text);
        REQUIRE(sc.has_secondary());
        const std::vector<glm::vec4> sum = reference_colors(mesh, sc, "sum");
        const std::vector<glm::vec4> primary = reference_colors(mesh, sc, "primary");
        for (const std::string encoding : {"json", "binary"}) {
            for (const std::string which : {"", "sum", "primary", "secondary"}) {
                const std::string ply = dir.file("spec.ply");
                std::vector<std::string> args{"light",      dir.file("cube.obj"),
                                              "--scene",    dir.file("spec.json"),
                                              "--server",   s.address().to_string(),
                                              "--encoding", encoding,
                                              "-o",         ply};
                if (!which.empty()) args.insert(args.end(), {"--colors", which});
                const run_result r = run_fflight(args);
                INFO(format << " " << encoding << "\n" << r);
                REQUIRE(r.status == 0);
                const client::triangle_mesh lit = client::read_ply(ply);
                REQUIRE(lit.colors.size() == mesh.vertex_count());
                const std::vector<glm::vec4> expected = reference_colors(mesh, sc, which.empty() ? "sum" : which);
                // 8 bits in the PLY; with unorm8 responses primary and secondary are rounded apart.
                float worst = 0.0f;
                bool differs_from_primary = false;
                for (std::size_t v = 0; v < expected.size(); ++v) {
                    worst = std::max(worst, max_abs((lit.colors[v] - expected[v])));
                    differs_from_primary |= max_abs((lit.colors[v] - primary[v])) > 10.0f / 255.0f;
                }
                CHECK(worst * 255.0f <= 1.5f);
                CHECK(differs_from_primary == (which != "primary"));
            }
        }
        // The reference's sum differs from its primary somewhere (the test means something).
        bool any = false;
        for (std::size_t v = 0; v < sum.size(); ++v) any |= sum[v] != primary[v];
        CHECK(any);
    }
}

TEST_CASE("fflight light: a point cloud with normals is lit, one without them refused", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    std::string with =
        "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
    std::string without = "";
    for (const char* p : {"1 0 0", "-1 0 0", "0 1 0", "0 -1 0", "0 0 1", "0 0 -1"}) {
        with += std::string(p) + " " + p + "\n";
        without += std::string("v ") + p + "\n";
    }
    write_file(dir.file("points.ply"), with);
    write_file(dir.file("bare.obj"), without);
    const run_result lit = run_fflight({"light", dir.file("points.ply"), "--server", s.address().to_string(), "-o",
                                        dir.file("lit.ply"), "--png", dir.file("lit.png")});
    INFO(lit);
    REQUIRE(lit.status == 0);
    const client::triangle_mesh m = client::read_ply(dir.file("lit.ply"));
    check_lit_ply(m, 6);
    CHECK(m.triangle_count() == 0);
    CHECK(has_png_signature(dir.file("lit.png")));

    const run_result refused =
        run_fflight({"light", dir.file("bare.obj"), "--server", s.address().to_string(), "-o", dir.file("bare.ply")});
    INFO(refused);
    CHECK(refused.status == 1);
    CHECK(contains(refused.err, "without normals"));
    CHECK_FALSE(fs::exists(dir.file("bare.ply")));
}

TEST_CASE("fflight light: --face, --colors and --crease-angle accept only their values", "[client]") {
    for (const auto& [option, value] :
         {std::pair<std::string, std::string>{"--face", "sideways"}, {"--colors", "both"}, {"--crease-angle", "200"}}) {
        const run_result r = run_fflight({"light", option, value, "-o", "/nonexistent/x.ply"});
        INFO(r);
        CHECK(r.status == 2);
        CHECK(contains(r.err, option));
        CHECK(contains(r.err, value));
    }
}

TEST_CASE("fflight light --scene: an invalid field names itself and fails", "[client]") {
    server_process s = server_process::start();
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    const std::string server = s.address().to_string();
    const std::pair<std::string, std::string> cases[] = {
        {R"({"lights": [{"spot_cutoff": 95}]})", "lights[0].spot_cutoff"},
        {R"({"lights": [{}, {"spot_cutof": 45}]})", "lights[1].spot_cutof"},
        {R"({"material": {"front": {"shininess": 200}}})", "material.front.shininess"},
        {R"({"output": {"format": "rgb565"}})", "output.format"},
    };
    for (const auto& [text, field] : cases) {
        write_file(dir.file("bad.json"), text);
        const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("bad.json"), "--server",
                                          server, "-o", dir.file("bad.ply")});
        INFO(text << "\n" << r);
        CHECK(r.status != 0);
        CHECK_FALSE(r.timed_out);
        CHECK(contains(r.err, field));
        CHECK_FALSE(fs::exists(dir.file("bad.ply")));
    }
}
