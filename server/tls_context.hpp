// TLS on the job port: the OpenSSL context built from --tls-cert,
// --tls-key, --tls-client-ca, --tls-allowed-subject and --tls-min-version
// (TLS 1.2 or 1.3 only, AEAD ciphers with forward secrecy, no compression,
// no renegotiation), the key file's checks, and the counters of refused
// handshakes. The server builds a context at start and again on SIGHUP
// (new connections take the new one; open ones keep theirs).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <boost/asio/ssl/context.hpp>

#include "config.hpp"

namespace fflight::server {

// The TLS options that go together: --tls-cert with --tls-key; --tls-client-ca
// with TLS on; --tls-allowed-subject with --tls-client-ca. Throws
// std::invalid_argument naming them.
void check_tls_options(const config& c);

// Throws std::runtime_error naming the option and the file when the key
// file cannot be read, is not a regular file, or is readable by its group
// or others (it must be 0600 or stricter, like an ssh key).
void check_key_file(const std::string& path, const char* option = "--tls-key");

// The server's context for new connections. Throws std::runtime_error with
// a message naming the file and what is wrong with it (unreadable, not PEM,
// the key not matching the certificate).
std::shared_ptr<boost::asio::ssl::context> make_tls_context(const config& c);

// Whether one of `allowed` is one of a certificate's names (its subject CN
// and subjectAltName DNS names, certificate_names): exact, case-insensitive.
bool subject_allowed(const std::vector<std::string>& cn_and_dns, const std::vector<std::string>& allowed);
// A certificate's subject CN and its DNS subjectAltNames.
std::vector<std::string> certificate_names(void* x509);

// Refused and failed TLS connections, for /metrics and `stats`.
struct tls_counters {
    std::atomic<std::uint64_t> handshake_failures{0};  // a handshake that failed (bad or no certificate, ...)
    std::atomic<std::uint64_t> handshake_timeouts{0};  // not finished within --tls-handshake-timeout
    std::atomic<std::uint64_t> plaintext_refused{0};   // a plaintext client on the TLS port
    std::atomic<std::uint64_t> tls_on_plain{0};        // a TLS client on a plaintext port
    std::atomic<std::uint64_t> reloads{0};             // contexts built again on SIGHUP
};

}  // namespace fflight::server
