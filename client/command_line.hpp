// A small, strict parser for one subcommand's options: every option is
// declared with its help and default, unknown ones are errors naming them,
// and --help prints the declarations.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace fflight::client {

struct usage_error : std::runtime_error {
    using std::runtime_error::runtime_error;
};

struct option_spec {
    std::string name;        // "--server"
    std::string value_name;  // "HOST:PORT"; empty for a flag
    std::string help;
    std::string default_value;  // shown in --help; used when absent
};

class command_line {
  public:
    command_line(std::string command, std::string synopsis, std::vector<option_spec> options,
                 std::size_t max_positional = 0);

    // More options (a group several subcommands share, like tls_option_specs()), before parse().
    void add_options(const std::vector<option_spec>& more) {
        options_.insert(options_.end(), more.begin(), more.end());
    }
    // Parses argv[first..]; throws usage_error. Returns false when --help was asked (help printed).
    bool parse(int argc, char** argv, int first);

    bool has(const std::string& name) const;
    std::string get(const std::string& name) const;  // the value or the default
    // Every value given to an option, in order (an option given twice keeps both here; get() has the last).
    std::vector<std::string> all(const std::string& name) const;
    double number(const std::string& name) const;  // finite
    // A count of at least `at_least` (a usage_error naming the option when below).
    std::uint64_t count(const std::string& name, std::uint64_t at_least = 0) const;
    // A duration as fflightd reads one ("1.5", "500ms", "30s"; fflight/units.hpp), never negative;
    // `positive`: over zero too.
    std::chrono::microseconds duration(const std::string& name, bool positive = false) const;
    // Refuses `a` and `b` given together, naming both.
    void exclusive(const std::string& a, const std::string& b) const;
    // The same, over zero and in milliseconds (a timeout of zero would fail every exchange at once).
    std::chrono::milliseconds timeout(const std::string& name) const;
    const std::vector<std::string>& positional() const { return positional_; }
    const std::string& command() const { return command_; }
    std::string help() const;
    // Text printed after the options in --help (exit codes, ...).
    void set_notes(std::string text) { notes_ = std::move(text); }

  private:
    const option_spec* find(const std::string& name) const;

    std::string command_, synopsis_, notes_;
    std::vector<option_spec> options_;
    std::size_t max_positional_;
    std::map<std::string, std::string> values_;
    std::vector<std::pair<std::string, std::string>> given_;  // every option and value, in order
    std::vector<std::string> positional_;
};

struct server_address;
// The one server of --server (health, light, verify); a usage_error naming the option when it is
// not one HOST:PORT.
server_address one_server(const command_line& cl);

// --token-file FILE: the server's shared secret (fflightd --token-file),
// also taken from FFLIGHT_TOKEN_FILE. Every subcommand that talks to a
// server declares it.
option_spec token_file_option();
// The token to send: "" when neither the option nor the variable is set.
// Throws usage_error naming the file and the problem.
std::string read_token(const command_line& cl);

}  // namespace fflight::client
