// The client's TLS context and its options (tls_client.hpp).
#include "tls_client.hpp"

#include <mutex>
#include <stdexcept>

#include <arpa/inet.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>

#include "command_line.hpp"

namespace fflight::client {

namespace {

std::mutex default_mutex;
std::shared_ptr<const tls_client_context> default_context;

std::string hint_for(const std::string& reason) {
    auto has = [&](const char* s) { return reason.find(s) != std::string::npos; };
    if (has("wrong version number") || has("packet length too long") || has("http request"))
        return " (the server answered in plaintext: is TLS on there? fflightd --tls-cert)";
    if (has("certificate required")) return " (the server wants a client certificate: --tls-cert, --tls-key)";
    if (has("handshake failure"))
        return " (the server refused the handshake: does it want a client certificate, or refuse the one given?)";
    if (has("unknown ca") || has("bad certificate") || has("certificate unknown") || has("access denied") ||
        has("certificate expired"))
        return " (the server refused the client certificate)";
    if (has("certificate verify failed")) return " (the server's certificate: see --tls-ca, --tls-server-name)";
    return "";
}

}  // namespace

std::string tls_error_text(unsigned long first_error) {
    std::string out;
    auto add = [&](unsigned long e) {
        const char* reason = ERR_reason_error_string(e);
        out += (out.empty() ? "" : "; ") + std::string(reason ? reason : "error " + std::to_string(e));
    };
    if (first_error != 0) add(first_error);
    while (const unsigned long e = ERR_get_error()) add(e);
    if (out.empty()) return "TLS error";
    return out + hint_for(out);
}

tls_client_context::tls_client_context(const tls_options& options) : options_(options) {
    SSL_CTX* ctx = SSL_CTX_new(TLS_client_method());
    if (!ctx) throw std::runtime_error("TLS: " + tls_error_text());
    ctx_ = ctx;
    SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
    SSL_CTX_set_options(ctx, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION | SSL_OP_IGNORE_UNEXPECTED_EOF);
    SSL_CTX_set_mode(ctx, SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_ACCEPT_MOVING_WRITE_BUFFER);
    SSL_CTX_set_verify(ctx, SSL_VERIFY_PEER, nullptr);
    // AES-128-GCM first in TLS 1.3 too (OpenSSL's default puts AES-256-GCM first), as fflightd does.
    SSL_CTX_set_ciphersuites(ctx, "TLS_AES_128_GCM_SHA256:TLS_AES_256_GCM_SHA384:TLS_CHACHA20_POLY1305_SHA256");
    const bool loaded = options.ca_file.empty()
                            ? SSL_CTX_set_default_verify_paths(ctx) == 1
                            : SSL_CTX_load_verify_locations(ctx, options.ca_file.c_str(), nullptr) == 1;
    if (!loaded) {
        const std::string why = tls_error_text();
        SSL_CTX_free(ctx);
        throw std::runtime_error("--tls-ca: cannot load " +
                                 (options.ca_file.empty() ? "the system's CA store" : options.ca_file) + ": " + why);
    }
    if (!options.cert_file.empty()) {
        if (SSL_CTX_use_certificate_chain_file(ctx, options.cert_file.c_str()) != 1) {
            const std::string why = tls_error_text();
            SSL_CTX_free(ctx);
            throw std::runtime_error("--tls-cert: cannot load " + options.cert_file + ": " + why);
        }
        if (SSL_CTX_use_PrivateKey_file(ctx, options.key_file.c_str(), SSL_FILETYPE_PEM) != 1 ||
            SSL_CTX_check_private_key(ctx) != 1) {
            const std::string why = tls_error_text();
            SSL_CTX_free(ctx);
            throw std::runtime_error("--tls-key: cannot use " + options.key_file + " with " + options.cert_file + ": " +
                                     why);
        }
    }
}

void tls_client_context::prepare(void* ssl_handle, const std::string& host) const {
    SSL* ssl = static_cast<SSL*>(ssl_handle);
    const std::string& name = options_.server_name.empty() ? host : options_.server_name;
    in6_addr ip{};
    const bool is_ip = ::inet_pton(AF_INET, name.c_str(), &ip) == 1 || ::inet_pton(AF_INET6, name.c_str(), &ip) == 1;
    if (is_ip) {
        X509_VERIFY_PARAM_set1_ip_asc(SSL_get0_param(ssl), name.c_str());
    } else {
        SSL_set_tlsext_host_name(ssl, name.c_str());
        SSL_set1_host(ssl, name.c_str());
    }
}

tls_client_context::~tls_client_context() { SSL_CTX_free(static_cast<SSL_CTX*>(ctx_)); }

void set_default_tls(std::shared_ptr<const tls_client_context> context) {
    std::lock_guard lock(default_mutex);
    default_context = std::move(context);
}

std::shared_ptr<const tls_client_context> default_tls() {
    std::lock_guard lock(default_mutex);
    return default_context;
}

std::vector<option_spec> tls_option_specs() {
    return {
        {"--tls", "", "connect over TLS (implied by the other --tls-* options)", ""},
        {"--tls-ca", "FILE", "PEM CA certificates the server's must chain to (default: the system's store)", ""},
        {"--tls-cert", "FILE", "PEM client certificate, for a server that wants one (mutual TLS)", ""},
        {"--tls-key", "FILE", "PEM private key of --tls-cert", ""},
        {"--tls-server-name", "NAME", "the name the server's certificate must carry (default: the --server host)", ""},
    };
}

void apply_tls_options(const command_line& cl) {
    tls_options o;
    o.ca_file = cl.get("--tls-ca");
    o.cert_file = cl.get("--tls-cert");
    o.key_file = cl.get("--tls-key");
    o.server_name = cl.get("--tls-server-name");
    o.enabled = cl.has("--tls") || !o.ca_file.empty() || !o.cert_file.empty() || !o.server_name.empty();
    if (o.cert_file.empty() != o.key_file.empty())
        throw usage_error(cl.command() + ": --tls-cert and --tls-key go together");
    if (!o.enabled) {
        set_default_tls(nullptr);
        return;
    }
    try {
        set_default_tls(std::make_shared<const tls_client_context>(o));
    } catch (const std::exception& e) {
        throw usage_error(cl.command() + ": " + e.what());
    }
}

}  // namespace fflight::client
