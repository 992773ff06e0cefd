// retry_after_ms of the connection limit's and --max-receive-bytes' busy
// answers (server/retry_hint.hpp): the queued work's estimated time, rounded
// up to whole ms, within a floor and the job queue's own maximum.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "retry_hint.hpp"

using namespace fflight::server;

TEST_CASE("a busy answer's retry hint is the queued work's time, within its floor and an hour", "[retry]") {
    for (const std::uint64_t floor : {receive_retry_floor_ms, connection_retry_floor_ms}) {
        INFO("floor " << floor);
        CHECK(retry_after_ms(0, floor) == floor);  // nothing queued
        CHECK(retry_after_ms(-1, floor) == floor);
        CHECK(retry_after_ms(std::numeric_limits<double>::quiet_NaN(), floor) == floor);
        const double above = static_cast<double>(floor) * 3.5 / 1e3;  // seconds: 3.5 floors
        CHECK(retry_after_ms(above, floor) == static_cast<std::uint64_t>(std::ceil(above * 1e3)));
        CHECK(retry_after_ms(static_cast<double>(floor + 1) / 1e3, floor) == floor + 1);  // no rounding dust
        CHECK(retry_after_ms(1e9, floor) == max_retry_ms);
        CHECK(retry_after_ms(std::numeric_limits<double>::infinity(), floor) == max_retry_ms);
    }
    CHECK(receive_retry_floor_ms >= 1);
    CHECK(connection_retry_floor_ms >= receive_retry_floor_ms);
}
