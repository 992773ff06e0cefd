// `fflightd --stdio`: requests on standard input (JSON lines, and binary
// frames mixed in, read by the same frame_reader as a TCP connection), one
// response each on standard output, in the order of the requests (jobs are
// still computed, and batched, as they come: an answer waits for the ones
// before it). Returns when stdin ends and every request is answered.
#pragma once

#include "config.hpp"
#include "fflight/request_handler.hpp"

namespace fflight::server {

int run_stdio(request_handler& handler, const config& c);

}  // namespace fflight::server
