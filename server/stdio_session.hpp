// `fflightd --stdio`: one JSON request per line on standard input, one
// response per line on standard output, pipelined (responses in completion
// order, paired by id). Returns when stdin ends and every job is answered.
#pragma once

#include "config.hpp"
#include "fflight/request_handler.hpp"

namespace fflight::server {

int run_stdio(request_handler& handler, const config& c);

}  // namespace fflight::server
