// The kernel sources: embedded, or read from FFLIGHT_KERNEL_DIR.
#include "kernel_sources.hpp"

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "kernel_files.h"

namespace fflight {

std::string kernel_dir() {
    const char* v = std::getenv("FFLIGHT_KERNEL_DIR");
    return v && *v ? std::string(v) : std::string();
}

namespace {

std::string read_file(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw std::runtime_error("FFLIGHT_KERNEL_DIR: cannot read " + path);
    std::string text;
    char buf[65536];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
    std::fclose(f);
    return text;
}

}  // namespace

std::vector<std::string> kernel_texts() {
    const std::string dir = kernel_dir();
    std::vector<std::string> texts;
    for (const kernel_sources::file& f : kernel_sources::files) {
        texts.push_back(dir.empty() ? std::string(*f.text) : read_file(dir + "/" + f.name));
    }
    return texts;
}

}  // namespace fflight
