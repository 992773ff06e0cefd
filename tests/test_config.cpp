// fflightd's options table (server/config.*) and the size and duration
// readers both programs share (fflight/units.hpp), without a server: every
// flag and variable, the defaults, the refusals and the help text.
#include <catch2/catch.hpp>

#include <cctype>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "command_line.hpp"
#include "config.hpp"
#include "fflight/units.hpp"
#include "test_support.hpp"

using namespace fflight;
using fflight::server::config;
using fflight::test::temp_dir;
using fflight::test::write_file;

namespace {

// No FFLIGHT_* option variable of the test's own environment leaks in.
void clear_option_variables() {
    for (const auto& o : config::describe()) ::unsetenv(o.env.c_str());
}

config parse(std::vector<std::string> args) {
    args.insert(args.begin(), "fflightd");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    return config::parse(static_cast<int>(argv.size()), argv.data());
}

// The message config::parse refuses `args` with ("" when it takes them).
std::string refusal(const std::vector<std::string>& args) {
    try {
        parse(args);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

// fflight's reading of a whole number (command_line::count).
std::uint64_t client_count(const std::string& value) {
    client::command_line cl("test", "", {{"--n", "N", "a count", "0"}});
    std::vector<std::string> args = {"fflight", "test", "--n", value};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    REQUIRE(cl.parse(static_cast<int>(argv.size()), argv.data(), 2));
    return cl.count("--n");
}

struct env_var {
    std::string name;
    env_var(std::string n, const std::string& value) : name(std::move(n)) { ::setenv(name.c_str(), value.c_str(), 1); }
    ~env_var() { ::unsetenv(name.c_str()); }
};

// Two values for an option and how value_of writes each back.
struct samples {
    std::string first, first_shown, second, second_shown;
};

}  // namespace

TEST_CASE("the defaults: the limits and timeouts in force without options", "[config]") {
    clear_option_variables();
    const config c = parse({});
    CHECK(c.max_message_bytes == std::size_t{512} << 20);
    CHECK(c.max_receive_bytes == std::size_t{2} << 30);
    CHECK(c.decode.max_vertices == std::size_t{1} << 24);
    CHECK(c.decode.max_lights == 4096);
    CHECK(c.dispatch.large_job_vertices == std::size_t{1} << 16);
    CHECK(c.read_timeout == std::chrono::seconds(30));
    CHECK(c.idle_timeout == std::chrono::seconds(60));
    CHECK(c.write_timeout == std::chrono::seconds(30));
    CHECK(c.grace_period == std::chrono::seconds(30));
    // The constants that lived in session.cpp, server.cpp, server_context.hpp,
    // metrics_http.cpp and main.cpp before they were options.
    CHECK(c.receive_buffer_bytes == 64 * 1024);
    CHECK(c.max_id_envelope_bytes == std::size_t{1} << 20);
    CHECK(c.linger_timeout == std::chrono::seconds(2));
    CHECK(c.offload_bytes == std::size_t{1} << 20);
    CHECK(c.offload_vertices == std::size_t{1} << 15);
    CHECK(c.codec_threads == 2);
    CHECK(c.finish_timeout == std::chrono::seconds(5));
    CHECK(c.drain_poll == std::chrono::milliseconds(20));
    CHECK(c.refuse_timeout == std::chrono::seconds(2));
    CHECK(c.accept_retry_delay == std::chrono::milliseconds(100));
    CHECK(c.metrics_timeout == std::chrono::seconds(10));
    CHECK(c.metrics_max_request_bytes == 8192);
    CHECK(c.descriptor_reserve == 64);

    const std::map<std::string, std::string> shown = {{"--max-message-bytes", "512M"},
                                                      {"--max-receive-bytes", "2G"},
                                                      {"--max-vertices", "16M"},
                                                      {"--large-job-vertices", "64k"},
                                                      {"--max-lights", "4096"},
                                                      {"--read-timeout", "30s"},
                                                      {"--idle-timeout", "60s"},
                                                      {"--drain-poll", "20ms"},
                                                      {"--listen", "127.0.0.1:7878"},
                                                      {"--metrics-listen", "off"},
                                                      {"--stdio", "off"},
                                                      {"--max-queue-delay-us", "100"},
                                                      {"--slice-vertices", "32768"},
                                                      {"--default-deadline", "0"},
                                                      {"--max-queue-time", "1000"}};
    for (const auto& [flag, text] : shown) {
        INFO(flag);
        CHECK(config::value_of(c, flag) == text);
    }
}

TEST_CASE("every option is set by its flag and by its variable, and the flag wins", "[config]") {
    clear_option_variables();
    temp_dir dir("fflight_config");
    write_file(dir.file("a"), "first-secret-0123456789\n");
    write_file(dir.file("b"), "second-secret-0123456789\n");
    const std::map<std::string, samples> by_kind = {
        {"SIZE", {"3k", "3072", "5", "5"}},
        {"COUNT", {"3k", "3072", "5", "5"}},
        {"DURATION", {"1.5", "1500ms", "250ms", "250ms"}},
        {"HOST:PORT", {"127.0.0.1:9001", "127.0.0.1:9001", "[::1]:9002", "[::1]:9002"}},
        {"NAME", {"reference", "reference", "opencl", "opencl"}},
        {"WHICH", {"all", "all", "0,1:split=2", "0,1:split=2"}},
        {"FILE", {dir.file("a"), dir.file("a"), dir.file("b"), dir.file("b")}},
        {"", {"1", "on", "false", "off"}},
    };
    // --max-receive-bytes may not fall below --max-message-bytes (512M); the
    // vector width is one of a few; --specialize is on by default.
    const std::map<std::string, samples> by_flag = {
        {"--max-receive-bytes", {"3G", "3G", "5G", "5G"}},   {"--vector-width", {"8", "8", "4", "4"}},
        {"--specialize", {"off", "off", "on", "on"}},        {"--default-deadline", {"3000", "3000", "250", "250"}},
        {"--tls-min-version", {"1.3", "1.3", "1.2", "1.2"}}, {"--max-queue-time", {"3000", "3000", "250", "250"}}};
    const config defaults;
    for (const auto& o : config::describe()) {
        INFO(o.flag << " " << o.env);
        const auto special = by_flag.find(o.flag);
        REQUIRE((special != by_flag.end() || by_kind.count(o.value_name) == 1));
        const samples s = special != by_flag.end() ? special->second : by_kind.at(o.value_name);
        const bool is_switch = o.value_name.empty();

        const config by_flag_only =
            parse(is_switch ? std::vector<std::string>{special == by_flag.end() ? o.flag : o.flag + "=" + s.first}
                            : std::vector{o.flag, s.first});
        CHECK(config::value_of(by_flag_only, o.flag) == s.first_shown);
        CHECK(config::value_of(by_flag_only, o.flag) != config::value_of(defaults, o.flag));
        {
            env_var v(o.env, s.first);
            CHECK(config::value_of(parse({}), o.flag) == s.first_shown);
            CHECK(config::value_of(parse({o.flag + "=" + s.second}), o.flag) == s.second_shown);
        }
        CHECK(config::value_of(parse({}), o.flag) == config::value_of(defaults, o.flag));
    }
}

TEST_CASE("each option's variable is FFLIGHT_ and its flag in capitals", "[config]") {
    for (const auto& o : config::describe()) {
        std::string expected = "FFLIGHT_";
        for (const char ch : o.flag.substr(2)) expected += ch == '-' ? '_' : static_cast<char>(std::toupper(ch));
        CHECK(o.env == expected);
    }
}

TEST_CASE("sizes: k, M and G are 2^10, 2^20, 2^30 in both programs", "[config]") {
    clear_option_variables();
    const std::vector<std::pair<std::string, std::uint64_t>> cases = {
        {"0", 0},
        {"4096", 4096},
        {"64k", std::uint64_t{64} << 10},
        {"64K", std::uint64_t{64} << 10},
        {"1M", std::uint64_t{1} << 20},
        {"3G", std::uint64_t{3} << 30},
        {"18446744073709551615", ~std::uint64_t{0}},
    };
    for (const auto& [text, value] : cases) {
        INFO(text);
        CHECK(parse_size(text, "--x") == value);
        CHECK(client_count(text) == value);
        if (value != 0 && value <= std::size_t{1} << 40) {
            CHECK(parse({"--large-job-vertices", text}).dispatch.large_job_vertices == value);
        }
    }
    // The case: the client's 64k job is exactly the server's threshold.
    CHECK(client_count("64k") == parse({"--large-job-vertices", "64k"}).dispatch.large_job_vertices);
    for (const std::uint64_t n : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{4096}, std::uint64_t{65536},
                                  std::uint64_t{65537}, std::uint64_t{3} << 20, std::uint64_t{5} << 30}) {
        CHECK(parse_size(format_size(n), "--x") == n);
    }
}

TEST_CASE("durations: a bare number is seconds; us, ms, s and m", "[config]") {
    clear_option_variables();
    using std::chrono::microseconds;
    const std::vector<std::pair<std::string, microseconds>> cases = {
        {"1.5", std::chrono::milliseconds(1500)},
        {"500ms", std::chrono::milliseconds(500)},
        {"30s", std::chrono::seconds(30)},
        {"2m", std::chrono::minutes(2)},
        {"250us", microseconds(250)},
        {".5", std::chrono::milliseconds(500)},
        {"0", microseconds(0)},
    };
    for (const auto& [text, value] : cases) {
        INFO(text);
        CHECK(parse_duration(text, "--x") == value);
        CHECK(parse_duration(format_duration(value), "--x") == value);
    }
    CHECK(parse({"--read-timeout", "1.5"}).read_timeout == std::chrono::milliseconds(1500));
    CHECK(parse({"--read-timeout", "500ms"}).read_timeout == std::chrono::milliseconds(500));
    CHECK(parse({"--idle-timeout=2m"}).idle_timeout == std::chrono::minutes(2));
    // Zero is a value where it breaks nothing.
    CHECK(parse({"--grace-period", "0"}).grace_period.count() == 0);
    CHECK(parse({"--linger-timeout", "0"}).linger_timeout.count() == 0);
}

TEST_CASE("refusals name the option and what was wrong", "[config]") {
    clear_option_variables();
    const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
        {{"--read-timeout", "0"}, "--read-timeout: '0' is no time at all"},
        {{"--idle-timeout", "0s"}, "--idle-timeout: '0s' is no time at all"},
        {{"--write-timeout", "0.0001"}, "--write-timeout: '0.0001' is no time at all"},
        {{"--read-timeout", "-1"}, "--read-timeout: '-1' is negative"},
        {{"--read-timeout", "5x"}, "--read-timeout: '5x' is not a duration"},
        {{"--read-timeout", "1e3"}, "--read-timeout: '1e3' is not a duration"},
        {{"--max-vertices", "1.5"}, "--max-vertices: '1.5' is not a size"},
        {{"--max-vertices", "-1"}, "--max-vertices: '-1' is not a size"},
        {{"--max-vertices", "1T"}, "--max-vertices: '1T' is not a size"},
        {{"--max-vertices", "0"}, "--max-vertices: must be at least 1"},
        {{"--max-vertices", "99999999999999999999"}, "--max-vertices: '99999999999999999999' is too large"},
        {{"--max-vertices", "17179869184G"}, "--max-vertices: '17179869184G' is too large"},
        {{"--stdio=maybe"}, "--stdio: 'maybe' is not true or false"},
        {{"--device", "gpu"}, "--device: 'gpu' is not opencl or reference"},
        {{"--vector-width", "2"}, "--vector-width: '2' is not 0, 1, 4, 8 or 16"},
        {{"--specialize=2"}, "--specialize: '2' is not true or false"},
        {{"--listen", "nowhere"}, "--listen: expected HOST:PORT"},
        {{"--listen"}, "--listen needs a value"},
        {{"--nope"}, "unknown option '--nope'"},
        {{"--max-receive-bytes", "1M"}, "--max-receive-bytes (1048576) is below --max-message-bytes"},
    };
    for (const auto& [args, message] : cases) {
        INFO(args.front() << " -> " << message);
        CHECK_THAT(refusal(args), Catch::StartsWith(message));
    }
    {
        env_var v("FFLIGHT_READ_TIMEOUT", "0");
        CHECK_THAT(refusal({}), Catch::StartsWith("--read-timeout: '0' is no time at all"));
    }
    try {
        client_count("1.5");
        FAIL("1.5 taken as a count");
    } catch (const client::usage_error& e) {
        CHECK_THAT(std::string(e.what()), Catch::StartsWith("test: --n: '1.5' is not a size"));
    }
}

TEST_CASE("--help lists every option with its variable and its default, and the units and exit codes", "[config]") {
    const std::string help = config::help();
    // The help of an option as one line, however --help wrapped it.
    std::string unwrapped;
    for (std::size_t i = 0; i < help.size(); ++i) {
        if (help[i] == '\n' && help.compare(i + 1, 30, std::string(30, ' ')) == 0) {
            unwrapped += ' ';
            i += 30;
        } else {
            unwrapped += help[i];
        }
    }
    for (const auto& o : config::describe()) {
        INFO(o.flag);
        CHECK(help.find("  " + o.flag + " ") != std::string::npos);
        CHECK(help.find("[" + o.env + "]") != std::string::npos);
        if (!o.value_name.empty() && !o.default_value.empty()) {
            CHECK(unwrapped.find(o.help + " (default " + o.default_value + ")") != std::string::npos);
        }
    }
    CHECK(help.find("--version") != std::string::npos);
    CHECK(help.find(std::string(units_help)) != std::string::npos);
    CHECK(help.find("Exit status: 0") != std::string::npos);
    std::size_t from = 0;
    while (from < help.size()) {
        const std::size_t end = help.find('\n', from);
        CHECK(end - from <= 120);
        from = end + 1;
    }
}

TEST_CASE("--default-deadline takes milliseconds, 0 for none, at most an hour", "[config]") {
    clear_option_variables();
    CHECK(parse({}).default_deadline.count() == 0);
    CHECK(parse({"--default-deadline", "250"}).default_deadline == std::chrono::milliseconds(250));
    CHECK(parse({"--default-deadline", "3600000"}).default_deadline == std::chrono::hours(1));
    CHECK_THROWS_WITH(parse({"--default-deadline", "3600001"}), Catch::Contains("at most"));
    CHECK_THROWS(parse({"--default-deadline", "soon"}));
}
