// The client's side of TLS (fflight --tls, --tls-ca, --tls-cert, --tls-key,
// --tls-server-name): one OpenSSL context for the process, which every
// connection::open uses when TLS is on. The server's certificate is
// verified against --tls-ca (or the system's store) and its name against
// --tls-server-name (or the host connected to).
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace fflight::client {

struct tls_options {
    bool enabled = false;
    std::string ca_file;      // PEM CAs the server's certificate must chain to; empty: the system's store
    std::string cert_file;    // PEM client certificate (mutual TLS), with key_file
    std::string key_file;     //
    std::string server_name;  // the name the server's certificate must carry; empty: the host
};

// An SSL_CTX made from tls_options; throws std::runtime_error naming the file at fault.
class tls_client_context {
  public:
    explicit tls_client_context(const tls_options& options);
    ~tls_client_context();
    tls_client_context(const tls_client_context&) = delete;
    tls_client_context& operator=(const tls_client_context&) = delete;

    void* native() const { return ctx_; }  // SSL_CTX*
    // Sets up a new SSL* (of this context) for `host`: the name sent (SNI) and checked in the
    // server's certificate, --tls-server-name or the host (an IP address checked as one).
    void prepare(void* ssl, const std::string& host) const;
    const tls_options& options() const { return options_; }

  private:
    tls_options options_;
    void* ctx_ = nullptr;
};

// What connection::open uses when it is not given a context: set once from
// the command line (nullptr: plaintext).
void set_default_tls(std::shared_ptr<const tls_client_context> context);
std::shared_ptr<const tls_client_context> default_tls();

// OpenSSL's error queue as text (emptied), with a hint for the usual causes
// (a plaintext server, a refused client certificate, an unknown CA).
std::string tls_error_text(unsigned long first_error = 0);

struct option_spec;
class command_line;
// --tls, --tls-ca, --tls-cert, --tls-key, --tls-server-name: every subcommand that connects declares them.
std::vector<option_spec> tls_option_specs();
// Sets the default context from those options (usage_error for a bad combination or file).
void apply_tls_options(const command_line& cl);

}  // namespace fflight::client
