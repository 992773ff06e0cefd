#include "file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace fflight::client {

namespace {

[[noreturn]] void fail(const char* verb, const std::string& path, int err) {
    throw std::runtime_error(std::string("cannot ") + verb + " " + path + ": " + std::strerror(err));
}

// A descriptor closed when it goes out of scope.
struct descriptor {
    int fd = -1;
    ~descriptor() {
        if (fd >= 0) ::close(fd);
    }
};

int open_for_reading(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail("read", path, errno);
    struct stat st {};
    if (::fstat(fd, &st) == 0 && S_ISDIR(st.st_mode)) {
        ::close(fd);
        fail("read", path, EISDIR);
    }
    return fd;
}

// A recursive-descent check of JSON's grammar, stopping at the first byte that breaks it.
class json_checker {
  public:
    explicit json_checker(std::string_view t) : t_(t) {}

    std::optional<std::size_t> run() {
        space();
        if (!value(0)) return at_;
        space();
        if (at_ != t_.size()) return at_;
        return std::nullopt;
    }

  private:
    static constexpr int max_depth = 1024;

    bool more() const { return at_ < t_.size(); }
    char peek() const { return more() ? t_[at_] : '\0'; }
    void space() {
        while (more() && (peek() == ' ' || peek() == '\t' || peek() == '\n' || peek() == '\r')) ++at_;
    }
    bool literal(std::string_view word) {
        for (char c : word) {
            if (peek() != c) return false;
            ++at_;
        }
        return true;
    }
    bool digits() {
        if (!(peek() >= '0' && peek() <= '9')) return false;
        while (peek() >= '0' && peek() <= '9') ++at_;
        return true;
    }
    bool number() {
        const std::size_t start = at_;
        if (peek() == '-') ++at_;
        if (peek() == '0')
            ++at_;
        else if (!digits())
            return false;
        if (peek() == '.') {
            ++at_;
            if (!digits()) return false;
        }
        if (peek() == 'e' || peek() == 'E') {
            ++at_;
            if (peek() == '+' || peek() == '-') ++at_;
            if (!digits()) return false;
        }
        // A number beyond double's range is an error too (as the codec says); it starts here.
        const std::string text(t_.substr(start, at_ - start));
        if (!std::isfinite(std::strtod(text.c_str(), nullptr))) {
            at_ = start;
            return false;
        }
        return true;
    }
    bool string() {
        if (peek() != '"') return false;
        ++at_;
        while (more()) {
            const auto c = static_cast<unsigned char>(t_[at_]);
            if (c == '"') {
                ++at_;
                return true;
            }
            if (c < 0x20) return false;
            if (c == '\\') {
                ++at_;
                const char e = peek();
                if (e == 'u') {
                    ++at_;
                    for (int k = 0; k < 4; ++k, ++at_)
                        if (!std::isxdigit(static_cast<unsigned char>(peek()))) return false;
                    continue;
                }
                if (!e || !std::strchr("\"\\/bfnrt", e)) return false;
            }
            ++at_;
        }
        return false;
    }
    bool value(int depth) {
        if (depth > max_depth) return false;
        switch (peek()) {
            case '{':
                return object(depth);
            case '[':
                return array(depth);
            case '"':
                return string();
            case 't':
                return literal("true");
            case 'f':
                return literal("false");
            case 'n':
                return literal("null");
            default:
                return number();
        }
    }
    bool object(int depth) {
        ++at_;
        space();
        if (peek() == '}') {
            ++at_;
            return true;
        }
        for (;;) {
            space();
            if (!string()) return false;
            space();
            if (peek() != ':') return false;
            ++at_;
            space();
            if (!value(depth + 1)) return false;
            space();
            if (peek() == ',') {
                ++at_;
                continue;
            }
            if (peek() != '}') return false;
            ++at_;
            return true;
        }
    }
    bool array(int depth) {
        ++at_;
        space();
        if (peek() == ']') {
            ++at_;
            return true;
        }
        for (;;) {
            space();
            if (!value(depth + 1)) return false;
            space();
            if (peek() == ',') {
                ++at_;
                continue;
            }
            if (peek() != ']') return false;
            ++at_;
            return true;
        }
    }

    std::string_view t_;
    std::size_t at_ = 0;
};

}  // namespace

void check_readable(const std::string& path) { descriptor d{open_for_reading(path)}; }

std::string read_whole_file(const std::string& path) {
    descriptor d{open_for_reading(path)};
    std::string out;
    char buf[65536];
    for (;;) {
        const ssize_t n = ::read(d.fd, buf, sizeof buf);
        if (n > 0) {
            out.append(buf, static_cast<std::size_t>(n));
        } else if (n == 0) {
            return out;
        } else if (errno != EINTR) {
            fail("read", path, errno);
        }
    }
}

void write_whole_file(const std::string& path, std::string_view bytes) {
    descriptor d{::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666)};
    if (d.fd < 0) fail("write", path, errno);
    std::size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(d.fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) fail("write", path, errno);
        done += static_cast<std::size_t>(n);
    }
    const int fd = std::exchange(d.fd, -1);
    if (::close(fd) != 0) fail("write", path, errno);
}

std::optional<std::size_t> json_syntax_error(std::string_view text) { return json_checker(text).run(); }

std::string line_column(std::string_view text, std::size_t offset) {
    std::size_t line = 1, column = 1;
    for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
        if (text[i] == '\n') {
            ++line;
            column = 1;
        } else {
            ++column;
        }
    }
    return std::to_string(line) + ":" + std::to_string(column);
}

}  // namespace fflight::client
