// fflight health: exit 0 when the server is ready (docker's HEALTHCHECK),
// 1 when it answers but is not ready, 2 when it cannot be reached.
#include <cstdio>
#include <iostream>

#include "command_line.hpp"
#include "commands.hpp"
#include "connection.hpp"
#include "tls_client.hpp"

namespace fflight::client {

int health_command(int argc, char** argv) {
    command_line cl("health", "[--server HOST:PORT]",
                    {{"--server", "HOST:PORT", "the fflightd to ask", "127.0.0.1:7878"},
                     {"--timeout", "DURATION", "for the whole exchange", "5"},
                     token_file_option()});
    cl.add_options(tls_option_specs());
    if (!cl.parse(argc, argv, 2)) return 0;
    apply_tls_options(cl);
    const auto timeout = cl.timeout("--timeout");
    const server_address server = one_server(cl);
    const std::string token = read_token(cl);
    try {
        connection c = connection::open(server, timeout);
        c.send(encode_simple_request("\"health\"", op_kind::health, token), timeout);
        const response r = c.receive(timeout);
        if (!r.ok || !std::holds_alternative<health_status>(r.body)) {
            std::printf("%s: unexpected answer: %s\n", server.to_string().c_str(), r.message.c_str());
            return 1;
        }
        const health_status& h = std::get<health_status>(r.body);
        std::printf("%s: %s\n", server.to_string().c_str(), h.state.c_str());
        return h.ready ? 0 : 1;
    } catch (const std::exception& e) {
        std::printf("%s: unreachable: %s\n", server.to_string().c_str(), e.what());
        return 2;
    }
}

}  // namespace fflight::client
