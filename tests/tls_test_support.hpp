// What the TLS tests (test_tls.cpp, and the hostile-input battery over TLS)
// share: the test certificates, made once per run by
// scripts/make_test_certs.sh into a temporary directory removed at exit, and
// client contexts that trust them.
#pragma once

#include <stdlib.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "tls_client.hpp"

namespace fflight::test {

inline std::string tls_source_dir() {
    const char* d = std::getenv("FFLIGHT_TEST_SOURCE_DIR");
    if (!d || !*d) throw std::runtime_error("set FFLIGHT_TEST_SOURCE_DIR to the tests directory (ctest does)");
    return d;
}

inline std::string& tls_made_dir() {
    static std::string dir;  // removed at exit
    return dir;
}

inline void remove_tls_made_dir() {
    std::error_code ec;
    if (!tls_made_dir().empty()) std::filesystem::remove_all(tls_made_dir(), ec);
}

// The certificates (ca.pem, server.pem/.key, client.pem/.key, ...: see make_test_certs.sh).
inline const std::string& cert_dir() {
    static const std::string dir = [] {
        char pattern[] = "/tmp/fflight-tls-test-XXXXXX";
        if (!::mkdtemp(pattern)) throw std::runtime_error("mkdtemp failed");
        const std::string d = pattern;
        tls_made_dir() = d;
        std::atexit(remove_tls_made_dir);
        const std::string command =
            "sh '" + tls_source_dir() + "/../scripts/make_test_certs.sh' '" + d + "' >/dev/null";
        if (std::system(command.c_str()) != 0) throw std::runtime_error("make_test_certs.sh failed: " + command);
        return d;
    }();
    return dir;
}

inline std::string cert(const std::string& name) { return cert_dir() + "/" + name; }

// A client context trusting `ca` (ca.pem, ...), with the client certificate `identity` when given.
inline std::shared_ptr<const client::tls_client_context> client_tls(const std::string& ca,
                                                                    const std::string& identity = "") {
    client::tls_options o;
    o.enabled = true;
    o.ca_file = cert(ca + ".pem");
    if (!identity.empty()) {
        o.cert_file = cert(identity + ".pem");
        o.key_file = cert(identity + ".key");
    }
    return std::make_shared<const client::tls_client_context>(o);
}

}  // namespace fflight::test
