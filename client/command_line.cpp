#include "command_line.hpp"

#include "connection.hpp"
#include "file_io.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fflight/access_token.hpp"
#include "fflight/units.hpp"

namespace fflight::client {

command_line::command_line(std::string command, std::string synopsis, std::vector<option_spec> options,
                           std::size_t max_positional)
    : command_(std::move(command)),
      synopsis_(std::move(synopsis)),
      options_(std::move(options)),
      max_positional_(max_positional) {}

const option_spec* command_line::find(const std::string& name) const {
    for (const auto& o : options_) {
        if (o.name == name) return &o;
    }
    return nullptr;
}

bool command_line::parse(int argc, char** argv, int first) {
    for (int i = first; i < argc; ++i) {
        std::string arg = argv[i];
        if (arg == "--help" || arg == "-h") {
            std::fputs(help().c_str(), stdout);
            return false;
        }
        if (arg.size() > 1 && arg[0] == '-') {
            std::string value;
            bool has_value = false;
            if (const auto eq = arg.find('='); eq != std::string::npos) {
                value = arg.substr(eq + 1);
                arg = arg.substr(0, eq);
                has_value = true;
            }
            const option_spec* o = find(arg);
            if (!o)
                throw usage_error(command_ + ": unknown option '" + arg + "' (see fflight " + command_ + " --help)");
            if (o->value_name.empty()) {
                if (has_value) throw usage_error(command_ + ": " + arg + " takes no value");
                values_[arg] = "1";
            } else {
                if (!has_value) {
                    if (i + 1 >= argc)
                        throw usage_error(command_ + ": " + arg + " needs a value (" + o->value_name + ")");
                    value = argv[++i];
                }
                values_[arg] = value;
                given_.emplace_back(arg, value);
            }
        } else {
            if (positional_.size() >= max_positional_)
                throw usage_error(command_ + ": unexpected argument '" + arg + "'");
            positional_.push_back(arg);
        }
    }
    return true;
}

bool command_line::has(const std::string& name) const { return values_.count(name) != 0; }

std::string command_line::get(const std::string& name) const {
    if (auto it = values_.find(name); it != values_.end()) return it->second;
    const option_spec* o = find(name);
    return o ? o->default_value : std::string();
}

std::vector<std::string> command_line::all(const std::string& name) const {
    std::vector<std::string> out;
    for (const auto& [option, value] : given_)
        if (option == name) out.push_back(value);
    return out;
}

double command_line::number(const std::string& name) const {
    const std::string v = get(name);
    char* end = nullptr;
    const double d = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !std::isfinite(d))
        throw usage_error(command_ + ": " + name + ": '" + v + "' is not a number");
    return d;
}

std::uint64_t command_line::count(const std::string& name, std::uint64_t at_least) const {
    std::uint64_t n = 0;
    try {
        n = parse_size(get(name), name);  // k, M, G as fflightd reads them (fflight/units.hpp)
    } catch (const std::invalid_argument& e) {
        throw usage_error(command_ + ": " + e.what());
    }
    if (n < at_least)
        throw usage_error(command_ + ": " + name + ": '" + get(name) + "' is less than " + std::to_string(at_least));
    return n;
}

std::chrono::microseconds command_line::duration(const std::string& name, bool positive) const {
    std::chrono::microseconds d{};
    try {
        d = parse_duration(get(name), name);  // refuses negative durations
    } catch (const std::invalid_argument& e) {
        throw usage_error(command_ + ": " + e.what());
    }
    if (positive && d.count() <= 0)
        throw usage_error(command_ + ": " + name + ": '" + get(name) + "' is no time at all");
    return d;
}

void command_line::exclusive(const std::string& a, const std::string& b) const {
    if (has(a) && has(b)) throw usage_error(command_ + ": " + a + " and " + b + " exclude each other");
}

std::chrono::milliseconds command_line::timeout(const std::string& name) const {
    const auto d = std::chrono::ceil<std::chrono::milliseconds>(duration(name));
    if (d.count() <= 0) throw usage_error(command_ + ": " + name + ": '" + get(name) + "' is no time at all");
    return d;
}

std::string command_line::help() const {
    std::string h = "usage: fflight " + command_ + " " + synopsis_ + "\n\noptions:\n";
    for (const auto& o : options_) {
        std::string left = "  " + o.name + (o.value_name.empty() ? "" : " " + o.value_name);
        left.resize(std::max<std::size_t>(left.size() + 2, 28), ' ');
        h += left + o.help + (o.default_value.empty() ? "" : " (default " + o.default_value + ")") + "\n";
    }
    if (!notes_.empty()) h += "\n" + notes_;
    return h;
}

option_spec token_file_option() {
    return {"--token-file", "FILE", "the server's shared secret, when it requires one (or FFLIGHT_TOKEN_FILE)", ""};
}

server_address one_server(const command_line& cl) {
    try {
        return server_address::parse(cl.get("--server"));
    } catch (const std::invalid_argument& e) {
        throw usage_error(cl.command() + ": --server: " + e.what());
    }
}

std::string read_token(const command_line& cl) {
    std::string path = cl.get("--token-file");
    if (path.empty()) {
        const char* env = std::getenv("FFLIGHT_TOKEN_FILE");
        if (env) path = env;
    }
    if (path.empty()) return {};
    try {
        check_readable(path);  // its reason (errno) told: "cannot read PATH: No such file or directory"
    } catch (const std::exception& e) {
        throw usage_error(cl.command() + ": --token-file: " + e.what());
    }
    try {
        return access_token::from_file(path).value();
    } catch (const std::exception& e) {
        throw usage_error(e.what());
    }
}

}  // namespace fflight::client
