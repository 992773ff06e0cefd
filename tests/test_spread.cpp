// One big mesh spread over several servers (client/spread.*): the chunks, and
// the colors against one server's answer for the whole mesh, bit for bit, with
// every server up and with one killed mid-way.
#include "client_test_support.hpp"
#include "fflight/random_scene.hpp"
#include "file_io.hpp"
#include "spread.hpp"

namespace {

using client::chunk_range;

// The whole job on one server, in one binary request.
lit_colors light_on_one(const server_process& s, const job& j) {
    client::connection c = s.connect();
    c.send(encode_binary_request("1", j), 300s);
    client::raw_message raw = c.receive_raw(300s);
    response r = decode_binary_response(raw.text, std::move(raw.colors));
    INFO(r.message);
    REQUIRE(r.ok);
    REQUIRE(r.colors);
    return std::move(*r.colors);
}

// Whether each output of `a` and `b` has the same bytes over `vertices` vertices.
void check_same_colors(const lit_colors& a, const lit_colors& b, std::size_t vertices) {
    REQUIRE(a.format == b.format);
    const std::size_t bytes = vertices * lit_colors::bytes_per_vertex(a.format);
    const auto same = [&](const host_buffer& x, const host_buffer& y, const char* name) {
        INFO(name);
        REQUIRE(x.empty() == y.empty());
        if (x.empty()) return;
        REQUIRE(x.size() >= bytes);
        REQUIRE(y.size() >= bytes);
        CHECK(std::memcmp(x.data(), y.data(), bytes) == 0);
    };
    same(a.front, b.front, "front");
    same(a.back, b.back, "back");
    same(a.front_secondary, b.front_secondary, "front_secondary");
    same(a.back_secondary, b.back_secondary, "back_secondary");
}

}  // namespace

TEST_CASE("spread: chunk ranges cover the vertices in order, without overlap", "[client][spread]") {
    for (const auto& [vertices, chunk] :
         {std::pair<std::size_t, std::size_t>{0, 5}, {1, 5}, {10, 5}, {11, 5}, {1000003, 262144}, {7, 100}}) {
        INFO(vertices << " vertices, chunks of " << chunk);
        const std::vector<chunk_range> r = client::chunk_ranges(vertices, chunk);
        REQUIRE(!r.empty());
        CHECK(r.size() == std::max<std::size_t>(1, (vertices + chunk - 1) / chunk));
        std::size_t next = 0;
        for (const chunk_range& c : r) {
            CHECK(c.first == next);
            CHECK(c.count <= chunk);
            CHECK((c.count > 0 || vertices == 0));
            next += c.count;
        }
        CHECK(next == vertices);
    }
    CHECK_THROWS_AS(client::chunk_ranges(10, 0), std::invalid_argument);
}

TEST_CASE("spread: a chunk's job is the scene and its own vertices", "[client][spread]") {
    std::mt19937_64 rng(7);
    random_scene_options o;
    o.vertices = 1001;
    job whole = random_job(rng, o);
    for (const chunk_range range :
         {chunk_range{0, 16}, chunk_range{17, 300}, chunk_range{1000, 1}, chunk_range{5, 0}}) {
        INFO(range.first << "+" << range.count);
        const job part = client::chunk_job(whole, range);
        CHECK(part.mesh.vertex_count == range.count);
        CHECK(part.mesh.has_colors == whole.mesh.has_colors);
        CHECK(part.scene.lights.size() == whole.scene.lights.size());
        for (std::size_t i = 0; i < 3 * range.count; ++i) {
            REQUIRE(part.mesh.position_data()[i] == whole.mesh.position_data()[3 * range.first + i]);
            REQUIRE(part.mesh.normal_data()[i] == whole.mesh.normal_data()[3 * range.first + i]);
        }
        if (whole.mesh.has_colors) {
            for (std::size_t i = 0; i < 4 * range.count; ++i)
                REQUIRE(part.mesh.color_data()[i] == whole.mesh.color_data()[4 * range.first + i]);
        }
        // The padding past the last vertex is zeros, as the kernels need.
        const std::size_t padded = mesh::padded(range.count);
        for (std::size_t i = 3 * range.count; i < 3 * padded; ++i) REQUIRE(part.mesh.position_data()[i] == 0.0f);
    }
}

TEST_CASE("spread: a 5M-vertex mesh over three servers equals one server's answer, with one killed mid-way too",
          "[client][spread]") {
    std::vector<server_process> servers;
    for (int i = 0; i < 3; ++i) servers.push_back(server_process::start());
    std::mt19937_64 rng(2026);
    random_scene_options ro;
    ro.vertices = 5'000'000;
    ro.min_lights = 2;
    ro.max_lights = 4;
    job whole = random_job(rng, ro);
    // Every output: two-sided with the secondary colors apart.
    whole.scene.light_model.two_side = true;
    whole.scene.light_model.color_control = color_control::separate_specular_color;
    const lit_colors expected = light_on_one(servers[0], whole);

    client::spread_options o;
    for (const auto& s : servers) o.servers.push_back(s.address());
    o.chunk_vertices = 262144;

    {
        INFO("every server up");
        client::spread_report report;
        const lit_colors got = client::light_spread(whole, o, report);
        check_same_colors(got, expected, whole.mesh.vertex_count);
        CHECK(report.chunks == 20);
        CHECK(report.resent() == 0);
        std::size_t chunks = 0, vertices = 0;
        for (const auto& s : report.servers) {
            INFO(s.server);
            CHECK(s.failures == 0);
            chunks += s.chunks;
            vertices += s.vertices;
        }
        CHECK(chunks == report.chunks);
        CHECK(vertices == whole.mesh.vertex_count);
    }
    {
        INFO("the third server killed while it holds chunks, dropped at its first failure (no retry window)");
        o.retry_window = 0ms;
        bool killed = false;
        client::spread_report report;
        const lit_colors got = client::light_spread(whole, o, report, [&](const client::spread_progress& p) {
            if (!killed && p.chunks_done < p.chunks && p.in_flight[2] > 0) {
                servers[2].signal(SIGKILL);
                killed = true;
            }
        });
        REQUIRE(killed);
        check_same_colors(got, expected, whole.mesh.vertex_count);
        const client::spread_server_report& dead = report.servers[2];
        CHECK(dead.failed);
        CHECK(dead.failures >= 1);
        CHECK(!dead.failure.empty());
        CHECK(dead.resent >= 1);
        CHECK(report.resent() == dead.resent);
        CHECK(report.servers[0].failures == 0);
        CHECK(report.servers[1].failures == 0);
        CHECK(report.servers[0].chunks + report.servers[1].chunks + dead.chunks == report.chunks);
    }
}

TEST_CASE("spread: a server restarted on its port mid-way takes its share again", "[client][spread]") {
    const std::uint16_t port = free_port();
    const std::vector<std::string> args = {"--listen", "127.0.0.1:" + std::to_string(port)};
    std::optional<server_process> s(server_process::start(args));
    std::mt19937_64 rng(11);
    random_scene_options ro;
    ro.vertices = 2'000'000;
    job whole = random_job(rng, ro);
    const lit_colors expected = light_on_one(*s, whole);

    client::spread_options o;
    o.servers = {s->address()};
    o.chunk_vertices = 100000;
    o.retry_window = 120s;  // a server's start, warm-up included, on a slow machine
    bool restarted = false;
    client::spread_report report;
    const lit_colors got = client::light_spread(whole, o, report, [&](const client::spread_progress& p) {
        if (!restarted && p.chunks_done == 2) {
            s->signal(SIGKILL);
            s->wait(30s);
            s.reset();
            s.emplace(server_process::start(args));
            restarted = true;
        }
    });
    REQUIRE(restarted);
    check_same_colors(got, expected, whole.mesh.vertex_count);
    CHECK(report.servers[0].failures >= 1);
    CHECK(!report.servers[0].failed);
    CHECK(report.servers[0].chunks == report.chunks);
}

TEST_CASE("fflight light --server A,B and in chunks on one server writes the same PLY as on one server",
          "[client][spread]") {
    server_process a = server_process::start();
    server_process b = server_process::start();
    temp_dir dir("fflight_spread");
    const run_result one = run_fflight({"light", "--server", a.address().to_string(), "-o", dir.file("one.ply")});
    INFO(one);
    REQUIRE(one.status == 0);
    const run_result two = run_fflight({"light", "--server", a.address().to_string() + "," + b.address().to_string(),
                                        "-o", dir.file("two.ply"), "--chunk-vertices", "100"});
    INFO(two);
    REQUIRE(two.status == 0);
    CHECK(contains(two.out, "on 2 server(s)"));
    const run_result chunked = run_fflight(
        {"light", "--server", a.address().to_string(), "-o", dir.file("chunked.ply"), "--chunk-vertices", "64"});
    INFO(chunked);
    REQUIRE(chunked.status == 0);
    CHECK(contains(chunked.out, "chunk(s) of up to 64 vertices"));
    const std::string expected = client::read_whole_file(dir.file("one.ply"));
    CHECK(client::read_whole_file(dir.file("two.ply")) == expected);
    CHECK(client::read_whole_file(dir.file("chunked.ply")) == expected);

    // With --chunk-vertices, a mesh over the server's max_vertices is chunked to fit on that one server.
    server_process small = server_process::start({"--max-vertices", "5000"});
    const run_result fitted = run_fflight(
        {"light", "--server", small.address().to_string(), "-o", dir.file("fitted.ply"), "--chunk-vertices", "100000"});
    INFO(fitted);
    REQUIRE(fitted.status == 0);
    CHECK(contains(fitted.out, "chunk(s) of up to 5000 vertices"));
    CHECK(client::read_whole_file(dir.file("fitted.ply")) == expected);

    const run_result bad =
        run_fflight({"light", "--server", a.address().to_string(), "-o", dir.file("x.ply"), "--chunk-vertices", "-3"});
    INFO(bad);
    CHECK(bad.status == 2);
    CHECK(contains(bad.err, "--chunk-vertices"));
}
