// Errors the user can act on: scene-file syntax errors, file errors, refusals from the server.
#include "client_test_support.hpp"

// ---- errors the user can act on ------------------------------------------------------------

namespace {

// "LINE:COLUMN" of byte `offset`, counted independently of the client's line_column.
std::string position_of(const std::string& text, std::size_t offset) {
    const std::string before = text.substr(0, offset);
    const std::size_t line = static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n')) + 1;
    const auto last_newline = before.rfind('\n');
    const std::size_t column = last_newline == std::string::npos ? offset + 1 : offset - last_newline;
    return std::to_string(line) + ":" + std::to_string(column);
}

}  // namespace

TEST_CASE("fflight light: a scene file's JSON syntax error gives its line and column", "[client][file_errors]") {
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    // Each: the text up to the first wrong byte, and what follows it.
    const std::pair<std::string, std::string> cases[] = {
        {"{\n  \"lights\": [\n    {\"position\": [1, 2,", ", 3]}\n  ]\n}\n"},
        {"{\"material\": {\"front\": {\"shininess\": 20}}\n", ""},  // never closed: the end of the text
        {"{\n\t\"lights\": [{}]\n\t", "\"normalize\": true\n}"},    // a missing comma
        {"{\"lights\": [{\"spot_cutoff\": ", "1e999}]}"},           // beyond double's range
        {"", "]"},
    };
    for (const auto& [good, bad] : cases) {
        const std::string text = good + bad;
        write_file(dir.file("bad.json"), text);
        const std::string expected = dir.file("bad.json") + ":" + position_of(text, good.size()) + ": invalid JSON";
        // Refused while reading the scene: before any server is asked.
        const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("bad.json"), "--server",
                                          "127.0.0.1:" + std::to_string(free_port()), "-o", dir.file("bad.ply")});
        INFO(text << "\n" << r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, expected));
        CHECK_FALSE(fs::exists(dir.file("bad.ply")));
    }
}

TEST_CASE("fflight: a file that cannot be read or written says why (the errno's text)", "[client][file_errors]") {
    temp_dir dir("fflight_client");
    write_file(dir.file("cube.obj"), cube_obj());
    const std::string enoent = std::strerror(ENOENT);
    const std::string nowhere = "127.0.0.1:" + std::to_string(free_port());
    SECTION("the scene file") {
        const run_result r = run_fflight({"light", dir.file("cube.obj"), "--scene", dir.file("nope.json"), "--server",
                                          nowhere, "-o", dir.file("out.ply")});
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, "cannot read " + dir.file("nope.json") + ": " + enoent));
    }
    SECTION("the mesh file") {
        const run_result r = run_fflight({"light", dir.file("nope.obj"), "--server", nowhere, "-o", dir.file("o.ply")});
        INFO(r);
        CHECK(r.status == 1);
        CHECK(contains(r.err, "cannot read " + dir.file("nope.obj") + ": " + enoent));
    }
    SECTION("the token file, for every subcommand") {
        for (const std::string command : {"light", "verify", "bench", "health"}) {
            const run_result r = run_fflight({command, "--server", nowhere, "--token-file", dir.file("no-token")});
            INFO(r);
            CHECK(r.status == 2);
            CHECK(contains(r.err, "cannot read " + dir.file("no-token") + ": " + enoent));
        }
    }
    SECTION("the output files") {
        server_process s = server_process::start();
        const std::string missing_dir = dir.file("no/such/dir");
        const run_result ply = run_fflight(
            {"light", dir.file("cube.obj"), "--server", s.address().to_string(), "-o", missing_dir + "/lit.ply"});
        INFO(ply);
        CHECK(ply.status == 1);
        CHECK(contains(ply.err, "cannot write " + missing_dir + "/lit.ply: " + enoent));
        const run_result png = run_fflight({"light", dir.file("cube.obj"), "--server", s.address().to_string(), "-o",
                                            dir.file("lit.ply"), "--png", missing_dir + "/lit.png"});
        INFO(png);
        CHECK(png.status == 1);
        CHECK(contains(png.err, "cannot write " + missing_dir + "/lit.png: " + enoent));
    }
}

TEST_CASE("fflight health and verify take one --server: a list is a usage error naming it", "[client][one_server]") {
    const std::string list = "127.0.0.1:1,127.0.0.1:1";
    for (const std::string command : {"health", "verify"}) {
        const run_result r = run_fflight({command, "--server", list});
        INFO(r);
        CHECK(r.status == 2);
        CHECK(contains(r.err, "--server"));
        CHECK(contains(r.err, "'" + list + "'"));
        CHECK(contains(r.err, "not a list"));
        CHECK(r.out.empty());  // no mangled address printed
    }
}

TEST_CASE("fflight light prints the server's refusal as bench does: code, field and message",
          "[client][light_refused]") {
    temp_dir dir("fflight_client");
    const std::string token_file = dir.file("token");
    write_file(token_file, "light-token-0123456789abcdef\n");
    server_process s = server_process::start({"--token-file", token_file});
    write_file(dir.file("cube.obj"), cube_obj());
    const run_result r =
        run_fflight({"light", dir.file("cube.obj"), "--server", s.address().to_string(), "-o", dir.file("lit.ply")});
    INFO(r);
    CHECK(r.status == 1);
    // The info asked first is refused too: its limits are not checked, and the note says why.
    CHECK(contains(r.err, "limits of " + s.address().to_string() +
                              " not checked: it answered info with unauthorized: token: this server requires a token"));
    CHECK(contains(r.err,
                   s.address().to_string() + " refused the job: unauthorized: token: this server requires a token"));
    CHECK_FALSE(fs::exists(dir.file("lit.ply")));
}
