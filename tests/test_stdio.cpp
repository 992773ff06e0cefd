// The real `fflightd --stdio` as a child process: JSON lines in, JSON lines
// out, pipelined, for both devices, checked against the CPU reference.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "fflight/binary_frame.hpp"
#include "fflight/job_codec.hpp"
#include "fflight/reference.hpp"
#include "test_support.hpp"

extern char** environ;

using namespace fflight;
using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;

namespace {

std::string fflightd_path() {
    const char* p = std::getenv("FFLIGHTD");
    if (!p || !*p) {
        FAIL(
            "FFLIGHTD is not set: run this test through ctest, or set FFLIGHTD to the path of the "
            "fflightd binary");
    }
    return p;
}

// A child process with pipes to its stdin and stdout (stderr is inherited).
// Every wait has a deadline, so a hung server fails the test instead of
// blocking it; the destructor kills what is still running.
class child_process {
  public:
    explicit child_process(const std::vector<std::string>& args) {
        std::signal(SIGPIPE, SIG_IGN);  // a child that dies must not kill the test with it
        int in[2], out[2];
        REQUIRE(::pipe2(in, O_CLOEXEC) == 0);
        REQUIRE(::pipe2(out, O_CLOEXEC) == 0);
        posix_spawn_file_actions_t actions;
        posix_spawn_file_actions_init(&actions);
        posix_spawn_file_actions_adddup2(&actions, in[0], STDIN_FILENO);
        posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
        std::vector<char*> argv;
        for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        const int rc = posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
        posix_spawn_file_actions_destroy(&actions);
        ::close(in[0]);
        ::close(out[1]);
        stdin_ = in[1];
        stdout_ = out[0];
        INFO("posix_spawn " << args[0] << ": " << std::strerror(rc));
        REQUIRE(rc == 0);
        ::fcntl(stdin_, F_SETFL, O_NONBLOCK);
        ::fcntl(stdout_, F_SETFL, O_NONBLOCK);
    }
    child_process(const child_process&) = delete;
    child_process& operator=(const child_process&) = delete;

    ~child_process() {
        if (stdin_ >= 0) ::close(stdin_);
        if (stdout_ >= 0) ::close(stdout_);
        if (pid_ > 0 && !exit_status_) {
            ::kill(pid_, SIGKILL);
            int status = 0;
            ::waitpid(pid_, &status, 0);
        }
    }

    // Writes `text` whole to the child's stdin; false on timeout or a closed pipe.
    bool write(std::string_view text, std::chrono::milliseconds timeout = 10s) {
        const auto deadline = clock_type::now() + timeout;
        while (!text.empty()) {
            const ssize_t n = ::write(stdin_, text.data(), text.size());
            if (n > 0) {
                text.remove_prefix(static_cast<std::size_t>(n));
                continue;
            }
            if (n < 0 && errno != EAGAIN && errno != EINTR) return false;
            if (!wait_for(stdin_, POLLOUT, deadline)) return false;
        }
        return true;
    }

    void close_stdin() {
        ::close(stdin_);
        stdin_ = -1;
    }

    // The next line of the child's stdout without its '\n'; nothing on
    // timeout or at the end of the output.
    std::optional<std::string> read_line(std::chrono::milliseconds timeout) {
        const auto deadline = clock_type::now() + timeout;
        for (;;) {
            const auto nl = buffer_.find('\n');
            if (nl != std::string::npos) {
                std::string line = buffer_.substr(0, nl);
                buffer_.erase(0, nl + 1);
                return line;
            }
            if (eof_) return std::nullopt;
            char chunk[65536];
            const ssize_t n = ::read(stdout_, chunk, sizeof chunk);
            if (n > 0) {
                buffer_.append(chunk, static_cast<std::size_t>(n));
            } else if (n == 0) {
                eof_ = true;
            } else if (errno != EAGAIN && errno != EINTR) {
                eof_ = true;
            } else if (!wait_for(stdout_, POLLIN, deadline)) {
                return std::nullopt;
            }
        }
    }

    // The next `n` bytes of the child's stdout; nothing on timeout or at its end.
    std::optional<std::string> read_bytes(std::size_t n, std::chrono::milliseconds timeout) {
        const auto deadline = clock_type::now() + timeout;
        while (buffer_.size() < n) {
            if (eof_) return std::nullopt;
            char chunk[65536];
            const ssize_t got = ::read(stdout_, chunk, sizeof chunk);
            if (got > 0) {
                buffer_.append(chunk, static_cast<std::size_t>(got));
            } else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
                eof_ = true;
            } else if (!wait_for(stdout_, POLLIN, deadline)) {
                return std::nullopt;
            }
        }
        std::string out = buffer_.substr(0, n);
        buffer_.erase(0, n);
        return out;
    }

    bool at_eof() const { return eof_ && buffer_.find('\n') == std::string::npos; }
    const std::string& unterminated() const { return buffer_; }

    // The raw wait status once the child has exited, or nothing on timeout.
    std::optional<int> wait(std::chrono::milliseconds timeout) {
        const auto deadline = clock_type::now() + timeout;
        while (!exit_status_) {
            int status = 0;
            const pid_t r = ::waitpid(pid_, &status, WNOHANG);
            if (r == pid_) {
                exit_status_ = status;
            } else if (r < 0 && errno != EINTR) {
                FAIL("waitpid: " << std::strerror(errno));
            } else if (clock_type::now() >= deadline) {
                return std::nullopt;
            } else {
                ::usleep(10000);
            }
        }
        return exit_status_;
    }

  private:
    static bool wait_for(int fd, short events, clock_type::time_point deadline) {
        for (;;) {
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock_type::now());
            if (left.count() <= 0) return false;
            pollfd p{fd, events, 0};
            const int r = ::poll(&p, 1, static_cast<int>(left.count()));
            if (r > 0) return true;  // ready, hung up or in error: the next call says which
            if (r < 0 && errno != EINTR) return false;
        }
    }

    pid_t pid_ = -1;
    int stdin_ = -1;
    int stdout_ = -1;
    std::string buffer_;
    bool eof_ = false;
    std::optional<int> exit_status_;
};

// A job with something for every term: two-sided, separate specular, a
// spotlight with attenuation, a directional light, a non-uniform modelview.
job test_job() {
    scene s;
    s.modelview = glm::mat4(1.0f, 0.0f, 0.0f, 0.0f,  //
                            0.0f, 2.0f, 0.5f, 0.0f,  //
                            0.0f, 0.0f, 1.0f, 0.0f,  //
                            0.25f, -0.5f, -3.0f, 1.0f);
    s.normalize = true;
    s.front.specular = {0.7f, 0.6f, 0.5f, 1.0f};
    s.front.shininess = 20.0f;
    s.front.emission = {0.05f, 0.0f, 0.1f, 1.0f};
    s.back.diffuse = {0.2f, 0.9f, 0.3f, 0.5f};
    light l0 = light::gl_default(0);
    l0.position = {0.3f, 0.5f, 1.0f, 0.0f};
    light l1 = light::gl_default(1);
    l1.ambient = {0.1f, 0.1f, 0.2f, 1.0f};
    l1.diffuse = {0.9f, 0.4f, 0.2f, 1.0f};
    l1.specular = {1.0f, 1.0f, 1.0f, 1.0f};
    l1.position = {1.0f, 2.0f, 1.0f, 1.0f};
    l1.spot_direction = {-0.3f, -0.6f, -1.0f};
    l1.spot_cutoff = 60.0f;
    l1.spot_exponent = 3.0f;
    l1.attenuation = {1.0f, 0.1f, 0.02f};
    s.lights = {l0, l1};
    s.light_model.local_viewer = true;
    s.light_model.two_side = true;
    s.light_model.color_control = color_control::separate_specular_color;
    s.output.clamp = false;

    const std::size_t n = 50;
    job j;
    j.scene = s;
    j.mesh = mesh::allocate(n, false);
    for (std::size_t v = 0; v < n; ++v) {
        const float t = static_cast<float>(v) / static_cast<float>(n);
        float* p = j.mesh.position_data() + 3 * v;
        float* q = j.mesh.normal_data() + 3 * v;
        p[0] = std::cos(7.0f * t) * 1.5f;
        p[1] = std::sin(5.0f * t) * 1.5f;
        p[2] = t - 0.5f;
        q[0] = std::sin(11.0f * t);
        q[1] = std::cos(3.0f * t);
        q[2] = 0.5f + t;
    }
    return j;
}

// Compares one output of a response with the reference's.
// `skip`: vertices float32 cannot be expected to match (ill-conditioned).
void check_output(const nlohmann::json& got, const host_buffer& expected, std::size_t vertices, bool exact,
                  const std::vector<std::uint8_t>& skip, const char* name) {
    INFO("output " << name);
    REQUIRE(got.is_array());
    REQUIRE(got.size() == 4 * vertices);
    const float* e = expected.as<float>();
    std::size_t bad = 0, first = 0;
    for (std::size_t i = 0; i < 4 * vertices; ++i) {
        if (!exact && skip[i / 4]) continue;
        const float g = static_cast<float>(got[i].get<double>());
        const bool same = exact ? g == e[i] : std::fabs(g - e[i]) <= 1e-5f;
        if (!same && !bad++) first = i;
    }
    INFO(bad << " of " << 4 * vertices << " components differ, the first at " << first << ": got "
             << got[first].get<double>() << ", expected " << e[first]);
    CHECK(bad == 0);
}

void run_session(const std::string& device) {
    child_process server({fflightd_path(), "--stdio", "--device", device});

    const job j = test_job();
    std::string valid = encode_json_request("\"valid-1\"", j);
    // The same job with light 1's cutoff at 95: refused, the rest of it unread.
    std::string invalid = valid;
    const std::string cutoff = "\"spot_cutoff\":60";
    const auto at = invalid.find(cutoff);
    REQUIRE(at != std::string::npos);
    invalid.replace(at, cutoff.size(), "\"spot_cutoff\":95");
    invalid.replace(invalid.find("\"valid-1\""), 9, "\"bad\\n\\u00e9\"");

    job empty;
    empty.scene = j.scene;
    empty.mesh = mesh::allocate(0, false);

    const std::vector<std::string> requests = {
        encode_simple_request("1", op_kind::health),
        invalid,
        valid,
        "\n",  // a blank line is skipped
        encode_json_request("7", empty),
        "{\"id\":8,\"op\":\"light\",\"mesh\":\n",  // not JSON: an error without an id
        encode_simple_request("\"info\"", op_kind::info),
        encode_simple_request("-2.5", op_kind::stats),
    };
    for (const std::string& r : requests) REQUIRE(server.write(r));

    // id (as parsed JSON, dumped) → response; responses may come in any order.
    std::map<std::string, nlohmann::json> responses;
    std::map<std::string, std::string> lines;
    const std::size_t expected_responses = 7;
    for (std::size_t i = 0; i < expected_responses; ++i) {
        const std::optional<std::string> line = server.read_line(120s);
        INFO("response " << i << " of " << expected_responses);
        REQUIRE(line.has_value());
        INFO("line: " << *line);
        nlohmann::json r;
        REQUIRE_NOTHROW(r = nlohmann::json::parse(*line));
        REQUIRE(r.is_object());
        REQUIRE(r.contains("id"));
        REQUIRE(r["ok"].is_boolean());
        const std::string id = r["id"].dump();
        CHECK(responses.count(id) == 0);
        responses[id] = r;
        lines[id] = *line;
    }
    const std::vector<std::string> ids = {"1", "\"bad\\né\"", "\"valid-1\"", "7", "null", "\"info\"", "-2.5"};
    for (const std::string& id : ids) {
        INFO("id " << id);
        CHECK(responses.count(id) == 1);
    }
    REQUIRE(responses.size() == expected_responses);

    {
        const nlohmann::json& h = responses["1"];
        CHECK(h["ok"] == true);
        CHECK(h["live"] == true);
        CHECK(h["ready"] == true);
        CHECK(h["state"] == "ready");
    }
    {
        const nlohmann::json& e = responses["\"bad\\né\""];
        INFO(e.dump());
        CHECK(e["ok"] == false);
        CHECK(e["error"]["code"] == "invalid_argument");
        CHECK(e["error"]["field"] == "lights[1].spot_cutoff");
        CHECK_THAT(e["error"]["message"].get<std::string>(), Catch::Matchers::Contains("95"));
        CHECK(!e.contains("front"));
        // The codec reads it back the same way.
        const response d = decode_json_response(lines["\"bad\\né\""]);
        CHECK(!d.ok);
        CHECK(d.code == error_code::invalid_argument);
        CHECK(d.field == "lights[1].spot_cutoff");
    }
    {
        const nlohmann::json& p = responses["null"];
        CHECK(p["ok"] == false);
        CHECK(p["error"]["code"] == "parse_error");
    }
    {
        const nlohmann::json& v = responses["\"valid-1\""];
        INFO(lines["\"valid-1\""].substr(0, 400));
        REQUIRE(v["ok"] == true);
        const std::string dev = v["stats"]["device"].get<std::string>();
        if (device == "reference")
            CHECK(dev == "reference");
        else
            CHECK(dev.rfind("opencl:", 0) == 0);
        CHECK(v["stats"]["vertices"] == j.mesh.vertex_count);

        // The reference's colors for the job as the server read it.
        std::string id = "null";
        const request decoded = decode_json_request(valid, false, {}, id);
        lit_colors expected = lit_colors::allocate(decoded.job->scene, decoded.job->mesh.vertex_count);
        std::vector<std::uint8_t> skip;
        reference_light(*decoded.job, expected, &skip);
        const bool exact = device == "reference";
        const std::size_t n = j.mesh.vertex_count;
        REQUIRE(skip.size() == n);
        CHECK(std::count(skip.begin(), skip.end(), 1) <= 2);
        check_output(v["front"], expected.front, n, exact, skip, "front");
        check_output(v["back"], expected.back, n, exact, skip, "back");
        check_output(v["front_secondary"], expected.front_secondary, n, exact, skip, "front_secondary");
        check_output(v["back_secondary"], expected.back_secondary, n, exact, skip, "back_secondary");

        // And through the codec's own reader, too.
        const response d = decode_json_response(lines["\"valid-1\""]);
        REQUIRE(d.colors);
        CHECK(d.colors->vertex_count == n);
        CHECK(d.stats.device == dev);
    }
    {
        const nlohmann::json& e = responses["7"];
        CHECK(e["ok"] == true);
        CHECK(e["front"] == nlohmann::json::array());
        CHECK(e["back"] == nlohmann::json::array());
    }
    {
        const nlohmann::json& info = responses["\"info\""];
        CHECK(info["ok"] == true);
        CHECK(info["device"] == device);
        CHECK(!info["version"].get<std::string>().empty());
        CHECK(info["protocol"] == protocol_version);
        REQUIRE(info["devices"].is_array());
        CHECK(!info["devices"].empty());
        for (const auto& d : info["devices"]) {
            const std::string path = d["path"].get<std::string>();
            if (device == "reference")
                CHECK(path == "reference");
            else
                CHECK(path.rfind("opencl:", 0) == 0);
        }
        CHECK(info["limits"]["max_vertices"].is_number_unsigned());
    }
    {
        const nlohmann::json& st = responses["-2.5"];
        CHECK(st["ok"] == true);
        CHECK(st["counters"].is_object());
    }

    // After the requests, nothing more; with stdin closed the server ends cleanly.
    server.close_stdin();
    const std::optional<std::string> extra = server.read_line(60s);
    CHECK(!extra.has_value());
    CHECK(server.at_eof());
    CHECK(server.unterminated().empty());
    const std::optional<int> status = server.wait(60s);
    REQUIRE(status.has_value());
    CHECK(WIFEXITED(*status));
    CHECK(WEXITSTATUS(*status) == 0);
}

}  // namespace

TEST_CASE("fflightd --stdio --device reference answers pipelined requests", "[server]") { run_session("reference"); }

TEST_CASE("fflightd --stdio --device opencl answers pipelined requests", "[server]") { run_session("opencl"); }

TEST_CASE("fflightd --stdio refuses an over-long line and stays usable", "[server]") {
    child_process server({fflightd_path(), "--stdio", "--device", "reference", "--max-message-bytes", "200"});
    std::string big = R"({"id":1,"mesh":{"positions":[)";
    for (int i = 0; i < 60; ++i) big += "0.125,";
    big += R"(0],"normals":[]}})";
    big += "\n";
    REQUIRE(server.write(big));
    REQUIRE(server.write(encode_simple_request("2", op_kind::health)));
    std::map<std::string, nlohmann::json> responses;
    for (int i = 0; i < 2; ++i) {
        const std::optional<std::string> line = server.read_line(60s);
        REQUIRE(line.has_value());
        const nlohmann::json r = nlohmann::json::parse(*line);
        responses[r["id"].dump()] = r;
    }
    // Refused unread, as a TCP connection refuses it: the answer names the id its text starts with.
    REQUIRE(responses.count("1") == 1);
    CHECK(responses["1"]["error"]["code"] == "too_large");
    REQUIRE(responses.count("2") == 1);
    CHECK(responses["2"]["ok"] == true);
    server.close_stdin();
    const std::optional<int> status = server.wait(60s);
    REQUIRE(status.has_value());
    CHECK(WIFEXITED(*status));
    CHECK(WEXITSTATUS(*status) == 0);
}

TEST_CASE("fflightd --stdio counts its requests for the stats op", "[server]") {
    child_process server({fflightd_path(), "--stdio", "--device", "reference"});
    // One at a time, so each is answered (and counted) before the next.
    auto ask = [&](const std::string& request) {
        REQUIRE(server.write(request));
        const std::optional<std::string> line = server.read_line(60s);
        REQUIRE(line.has_value());
        return nlohmann::json::parse(*line);
    };
    CHECK(ask(R"({"id":1,"mesh":{"positions":[0,0,0,1,0,0],"normals":[0,0,1,0,0,1]}})"
              "\n")["ok"] == true);
    CHECK(ask(R"({"id":2,"mesh":{"positions":[0,0],"normals":[0,0,1]}})"
              "\n")["ok"] == false);
    const nlohmann::json st = ask(encode_simple_request("3", op_kind::stats));
    REQUIRE(st["ok"] == true);
    const nlohmann::json& counters = st["counters"];
    CHECK(counters["requests_ok"] == 1.0);
    CHECK(counters["requests_failed"] == 1.0);
    CHECK(counters["jobs"] == 1.0);
    CHECK(counters["vertices"] == 2.0);
    CHECK(counters["ready"] == 1.0);
    CHECK(counters["bytes_in"].get<double>() > 100.0);
    server.close_stdin();
    const std::optional<int> status = server.wait(60s);
    REQUIRE(status.has_value());
    CHECK(WIFEXITED(*status));
    CHECK(WEXITSTATUS(*status) == 0);
}

TEST_CASE("fflightd --stdio answers in the order of the requests, not of their completion", "[server]") {
    child_process server({fflightd_path(), "--stdio", "--device", "reference"});
    // A job that takes the reference a while, then requests answered at once:
    // in completion order the small ones would come first.
    job big = test_job();
    big.scene.lights.resize(8, big.scene.lights[1]);
    const std::size_t n = 100000;
    big.mesh = mesh::allocate(n, false);
    for (std::size_t v = 0; v < n; ++v) {
        const float t = static_cast<float>(v) / static_cast<float>(n);
        float* p = big.mesh.position_data() + 3 * v;
        float* q = big.mesh.normal_data() + 3 * v;
        p[0] = std::cos(7.0f * t);
        p[1] = std::sin(5.0f * t);
        p[2] = t;
        q[0] = std::sin(11.0f * t);
        q[1] = std::cos(3.0f * t);
        q[2] = 1.0f;
    }
    std::vector<std::string> ids = {"\"big\""};
    std::string input = encode_json_request(ids[0], big);
    for (int i = 1; i <= 8; ++i) {
        ids.push_back(std::to_string(i));
        input +=
            i % 2 ? encode_simple_request(ids.back(), op_kind::health) : encode_json_request(ids.back(), test_job());
    }
    input += "{\"id\":\"after\",\"op\":\n";  // refused at once (not JSON), answered in its turn too
    ids.push_back("null");
    REQUIRE(server.write(input, 60s));
    for (std::size_t i = 0; i < ids.size(); ++i) {
        const std::optional<std::string> line = server.read_line(120s);
        INFO("response " << i);
        REQUIRE(line.has_value());
        const nlohmann::json r = nlohmann::json::parse(*line);
        CHECK(r["id"].dump() == ids[i]);
        CHECK(r["ok"] == (ids[i] != "null"));
    }
    server.close_stdin();
    const std::optional<int> status = server.wait(60s);
    REQUIRE(status.has_value());
    CHECK(WIFEXITED(*status));
    CHECK(WEXITSTATUS(*status) == 0);
}

TEST_CASE("fflightd --stdio reads binary frames among the lines and answers them in binary", "[server]") {
    child_process server({fflightd_path(), "--stdio", "--device", "reference"});
    const job j = test_job();
    const binary_message m = encode_binary_request("\"frame\"", j);
    std::string input = m.head;
    for (const auto& sec : m.sections) input.append(reinterpret_cast<const char*>(sec.data()), sec.size());
    input += encode_simple_request("2", op_kind::health);
    REQUIRE(server.write(input));

    const std::optional<std::string> head = server.read_bytes(binary::header_bytes, 60s);
    REQUIRE(head.has_value());
    const binary::header h = binary::parse_header(std::span<const unsigned char, binary::header_bytes>(
        reinterpret_cast<const unsigned char*>(head->data()), binary::header_bytes));
    const std::optional<std::string> table = server.read_bytes(h.section_count * binary::section_entry_bytes, 60s);
    REQUIRE(table.has_value());
    const auto sections = binary::parse_sections(
        std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(table->data()), table->size()),
        h.section_count);
    const std::optional<std::string> envelope = server.read_bytes(h.envelope_bytes, 60s);
    REQUIRE(envelope.has_value());
    const nlohmann::json e = nlohmann::json::parse(*envelope);
    CHECK(e["id"] == "frame");
    CHECK(e["ok"] == true);
    // Four outputs (two-sided, separate specular) of 50 vertices, RGBA float32.
    REQUIRE(sections.size() == 4);
    for (const auto& sec : sections) {
        CHECK(sec.bytes == j.mesh.vertex_count * 16);
        REQUIRE(server.read_bytes(static_cast<std::size_t>(sec.bytes), 60s).has_value());
    }
    const std::optional<std::string> line = server.read_line(60s);
    REQUIRE(line.has_value());
    CHECK(nlohmann::json::parse(*line)["id"] == 2);
    server.close_stdin();
    const std::optional<int> status = server.wait(60s);
    REQUIRE(status.has_value());
    CHECK(WIFEXITED(*status));
    CHECK(WEXITSTATUS(*status) == 0);
}
