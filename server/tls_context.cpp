// The TLS context and its checks (tls_context.hpp).
#include "tls_context.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>

#include "log.hpp"

namespace fflight::server {

namespace ssl = boost::asio::ssl;

namespace {

// OpenSSL's error queue as text (emptied).
std::string openssl_errors() {
    std::string out;
    while (const unsigned long e = ERR_get_error()) {
        char text[256];
        ERR_error_string_n(e, text, sizeof text);
        out += (out.empty() ? "" : "; ") + std::string(text);
    }
    return out.empty() ? "unknown OpenSSL error" : out;
}

void check_readable(const std::string& path, const char* option) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw std::runtime_error(std::string(option) + ": cannot read " + path + ": " + std::strerror(errno));
    struct stat st {};
    const bool regular = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
    ::close(fd);
    if (!regular) throw std::runtime_error(std::string(option) + ": " + path + " is not a regular file");
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    return s;
}

// The suites of TLS 1.2 kept: ECDHE (forward secrecy) with an AEAD. TLS
// 1.3's own suites are all AEAD: OpenSSL's three, AES-128-GCM first rather
// than OpenSSL's AES-256-GCM (with AES-NI it costs about 30% less a byte; the
// server's order wins).
constexpr const char* tls13_suites = "TLS_AES_128_GCM_SHA256:TLS_AES_256_GCM_SHA384:TLS_CHACHA20_POLY1305_SHA256";
constexpr const char* tls12_ciphers =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:ECDHE-ECDSA-AES256-GCM-SHA384:"
    "ECDHE-RSA-AES256-GCM-SHA384:ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";

}  // namespace

void check_tls_options(const config& c) {
    if (c.tls_cert.empty() != c.tls_key.empty())
        throw std::invalid_argument("--tls-cert and --tls-key go together: give both, or neither");
    if (!c.tls() && (!c.tls_client_ca.empty() || !c.tls_allowed_subjects.empty()))
        throw std::invalid_argument("--tls-client-ca and --tls-allowed-subject need TLS on (--tls-cert, --tls-key)");
    if (!c.tls_allowed_subjects.empty() && c.tls_client_ca.empty())
        throw std::invalid_argument("--tls-allowed-subject needs --tls-client-ca (client certificates)");
}

void check_key_file(const std::string& path, const char* option) {
    check_readable(path, option);
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
        char mode[8];
        std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
        throw std::runtime_error(std::string(option) + ": " + path + " has mode " + mode +
                                 ": its group or other users can read the private key (chmod 600 " + path + ")");
    }
}

std::vector<std::string> certificate_names(void* x509) {
    auto* cert = static_cast<X509*>(x509);
    std::vector<std::string> names;
    if (auto* sans = static_cast<GENERAL_NAMES*>(X509_get_ext_d2i(cert, NID_subject_alt_name, nullptr, nullptr))) {
        for (int i = 0; i < sk_GENERAL_NAME_num(sans); ++i) {
            const GENERAL_NAME* n = sk_GENERAL_NAME_value(sans, i);
            if (n->type != GEN_DNS) continue;
            const ASN1_IA5STRING* s = n->d.dNSName;
            names.emplace_back(reinterpret_cast<const char*>(ASN1_STRING_get0_data(s)),
                               static_cast<std::size_t>(ASN1_STRING_length(s)));
        }
        GENERAL_NAMES_free(sans);
    }
    if (const X509_NAME* subject = X509_get_subject_name(cert)) {
        char cn[256];
        const int n = X509_NAME_get_text_by_NID(const_cast<X509_NAME*>(subject), NID_commonName, cn, sizeof cn);
        if (n > 0) names.insert(names.begin(), std::string(cn, static_cast<std::size_t>(n)));
    }
    return names;
}

bool subject_allowed(const std::vector<std::string>& cn_and_dns, const std::vector<std::string>& allowed) {
    for (const auto& name : cn_and_dns) {
        for (const auto& a : allowed) {
            if (lower(name) == lower(a)) return true;
        }
    }
    return false;
}

std::shared_ptr<ssl::context> make_tls_context(const config& c) {
    auto ctx = std::make_shared<ssl::context>(ssl::context::tls_server);
    SSL_CTX* n = ctx->native_handle();
    SSL_CTX_set_min_proto_version(n, c.tls_min_version == "1.3" ? TLS1_3_VERSION : TLS1_2_VERSION);
    // SSL_OP_NO_RENEGOTIATION: TLS 1.2 renegotiation refused either way
    // (OpenSSL 3 refuses the client-initiated kind by default too).
    SSL_CTX_set_options(n, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION | SSL_OP_CIPHER_SERVER_PREFERENCE);
    SSL_CTX_set_mode(n, SSL_MODE_RELEASE_BUFFERS);
    if (SSL_CTX_set_cipher_list(n, tls12_ciphers) != 1 || SSL_CTX_set_ciphersuites(n, tls13_suites) != 1)
        throw std::runtime_error("TLS: cannot set the cipher list: " + openssl_errors());

    check_readable(c.tls_cert, "--tls-cert");
    if (SSL_CTX_use_certificate_chain_file(n, c.tls_cert.c_str()) != 1)
        throw std::runtime_error("--tls-cert: " + c.tls_cert + " holds no usable PEM certificate: " + openssl_errors());
    check_key_file(c.tls_key);
    EVP_PKEY* key = nullptr;
    if (FILE* f = std::fopen(c.tls_key.c_str(), "r")) {
        key = PEM_read_PrivateKey(f, nullptr, nullptr, nullptr);
        std::fclose(f);
    }
    if (!key)
        throw std::runtime_error("--tls-key: " + c.tls_key + " holds no usable PEM private key: " + openssl_errors());
    const bool matches = SSL_CTX_use_PrivateKey(n, key) == 1 && SSL_CTX_check_private_key(n) == 1;
    EVP_PKEY_free(key);
    if (!matches) {
        throw std::runtime_error("--tls-key: the key in " + c.tls_key + " does not match the certificate in " +
                                 c.tls_cert + ": " + openssl_errors());
    }

    if (!c.tls_client_ca.empty()) {
        check_readable(c.tls_client_ca, "--tls-client-ca");
        if (SSL_CTX_load_verify_locations(n, c.tls_client_ca.c_str(), nullptr) != 1) {
            throw std::runtime_error("--tls-client-ca: " + c.tls_client_ca +
                                     " holds no usable PEM CA certificate: " + openssl_errors());
        }
        // The CAs named to the client, so it can pick its certificate.
        if (STACK_OF(X509_NAME)* names = SSL_load_client_CA_file(c.tls_client_ca.c_str())) {
            SSL_CTX_set_client_CA_list(n, names);
        }
        ctx->set_verify_mode(ssl::verify_peer | ssl::verify_fail_if_no_peer_cert);
        ctx->set_verify_callback([allowed = c.tls_allowed_subjects](bool preverified, ssl::verify_context& v) {
            X509_STORE_CTX* store = v.native_handle();
            X509* cert = X509_STORE_CTX_get_current_cert(store);
            if (!preverified) {
                const int err = X509_STORE_CTX_get_error(store);
                std::string who;
                for (const auto& name : certificate_names(cert)) who += (who.empty() ? "" : ",") + name;
                log_warn("refusing a client certificate (" + who + "): " + X509_verify_cert_error_string(err));
                return false;
            }
            // The client's own certificate (depth 0): its names against the list.
            if (allowed.empty() || X509_STORE_CTX_get_error_depth(store) != 0) return true;
            const std::vector<std::string> names = certificate_names(cert);
            if (subject_allowed(names, allowed)) return true;
            std::string who;
            for (const auto& name : names) who += (who.empty() ? "" : ",") + name;
            log_warn("refusing a client certificate: none of its names (" + (who.empty() ? "none" : who) +
                     ") is on --tls-allowed-subject");
            X509_STORE_CTX_set_error(store, X509_V_ERR_APPLICATION_VERIFICATION);
            return false;
        });
    }
    return ctx;
}

}  // namespace fflight::server
