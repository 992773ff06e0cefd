// The fflight client's latency histogram against known distributions.
#include "client_test_support.hpp"

// ---- the histogram ------------------------------------------------------------------------

TEST_CASE("histogram: a uniform distribution's percentiles within 1/128", "[client]") {
    histogram h;
    for (std::uint64_t v = 1; v <= 100000; ++v) h.record(v);
    CHECK(h.count() == 100000);
    CHECK(h.min() == 1);
    CHECK(h.max() == 100000);
    CHECK(h.mean() == Approx(50000.5));
    CHECK(h.percentile(0) == 1);
    CHECK(h.percentile(100) == 100000);
    for (const double p : {1.0, 10.0, 25.0, 50.0, 75.0, 90.0, 99.0, 99.9, 99.99}) {
        const double exact = p * 1000.0;  // the smallest v with p% of the values <= v
        const auto got = static_cast<double>(h.percentile(p));
        INFO("p" << p << " = " << got << ", exactly " << exact);
        CHECK(got >= exact - 1.0);
        CHECK(got <= exact * (1.0 + 1.0 / 128.0));
    }
    std::uint64_t last = 0;
    for (double p = 0; p <= 100.0; p += 0.5) {
        CHECK(h.percentile(p) >= last);
        last = h.percentile(p);
    }
}

TEST_CASE("histogram: exact percentiles of small values, whatever the rounding of p / 100", "[client]") {
    // Values below 128 have a bucket each: the percentiles are exact.
    histogram h;
    for (std::uint64_t v = 1; v <= 100; ++v) h.record(v);
    for (std::uint64_t p = 1; p <= 100; ++p) {
        INFO("p" << p);
        CHECK(h.percentile(static_cast<double>(p)) == p);  // 0.07 * 100 is 7.000000000000001
    }
    CHECK(h.percentile(0.5) == 1);
    CHECK(h.percentile(99.5) == 100);

    // 99.9% of 1000 values is 999 of them (99.9 / 100 * 1000 is 999.0000000000001).
    histogram tail;
    for (int k = 0; k < 999; ++k) tail.record(10);
    tail.record(1000000);
    CHECK(tail.percentile(99.9) == 10);
    CHECK(tail.percentile(99.95) == 1000000);
}

TEST_CASE("histogram: a constant is every percentile exactly", "[client]") {
    for (const std::uint64_t value : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{127}, std::uint64_t{1234567},
                                      std::uint64_t{987654321987}}) {
        histogram h;
        for (int k = 0; k < 1000; ++k) h.record(value);
        INFO("value " << value);
        CHECK(h.min() == value);
        CHECK(h.max() == value);
        CHECK(h.mean() == Approx(static_cast<double>(value)));
        for (const double p : {0.0, 0.1, 50.0, 90.0, 99.0, 99.999, 100.0}) CHECK(h.percentile(p) == value);
    }
}

TEST_CASE("histogram: a two-point distribution, 90% at 1 ms and 10% at 100 ms", "[client]") {
    constexpr std::uint64_t fast = 1000000, slow = 100000000;  // ns
    const auto near = [](std::uint64_t got, std::uint64_t want) {
        return static_cast<double>(got) >= static_cast<double>(want) &&
               static_cast<double>(got) <= static_cast<double>(want) * (1.0 + 1.0 / 128.0);
    };
    for (const std::uint64_t n : {10, 100, 1000, 12340, 100000}) {
        histogram h;
        for (std::uint64_t k = 0; k < n; ++k) h.record(k % 10 == 9 ? slow : fast);
        INFO(n << " values: p50 " << h.percentile(50) << ", p90 " << h.percentile(90) << ", p91 " << h.percentile(91));
        CHECK(h.min() == fast);
        CHECK(h.max() == slow);
        CHECK(h.percentile(0) == fast);
        CHECK(near(h.percentile(10), fast));
        CHECK(near(h.percentile(50), fast));
        CHECK(near(h.percentile(90), fast));
        CHECK(near(h.percentile(91), slow));
        CHECK(near(h.percentile(99), slow));
        CHECK(near(h.percentile(99.9), slow));
        CHECK(h.percentile(100) == slow);
        CHECK(h.mean() == Approx(0.9 * fast + 0.1 * slow));
    }
}

TEST_CASE("histogram: an empty one reports zeros", "[client]") {
    const histogram h;
    CHECK(h.count() == 0);
    CHECK(h.min() == 0);
    CHECK(h.max() == 0);
    CHECK(h.mean() == 0.0);
    for (const double p : {0.0, 50.0, 99.0, 100.0}) CHECK(h.percentile(p) == 0);

    histogram merged;
    merged.merge(h);
    CHECK(merged.count() == 0);
    CHECK(merged.min() == 0);
    CHECK(merged.percentile(50) == 0);
}

TEST_CASE("histogram: merging two equals recording all values in one", "[client]") {
    std::mt19937_64 rng(42);
    std::lognormal_distribution<double> latency(std::log(2e6), 1.0);  // ns, around 2 ms
    histogram a, b, all;
    for (int k = 0; k < 50000; ++k) {
        const auto v = static_cast<std::uint64_t>(latency(rng));
        (k % 3 == 0 ? a : b).record(v);
        all.record(v);
    }
    histogram empty_first;
    empty_first.merge(a);
    empty_first.merge(b);
    a.merge(b);
    for (const histogram* m : {&a, &empty_first}) {
        CHECK(m->count() == all.count());
        CHECK(m->min() == all.min());
        CHECK(m->max() == all.max());
        CHECK(m->mean() == Approx(all.mean()));
        for (double p = 0; p <= 100.0; p += 0.25) {
            INFO("p" << p);
            CHECK(m->percentile(p) == all.percentile(p));
        }
        CHECK(m->percentile(99.99) == all.percentile(99.99));
    }
}

TEST_CASE("histogram: values of hours in nanoseconds, and the largest value", "[client]") {
    constexpr std::uint64_t hour = 3600ull * 1000000000ull;
    histogram h;
    const std::vector<std::uint64_t> values = {1, hour / 2, hour, 2 * hour, 5 * hour, 24 * hour};
    for (const auto v : values) h.record(v);
    CHECK(h.min() == 1);
    CHECK(h.max() == 24 * hour);
    CHECK(h.percentile(100) == 24 * hour);
    CHECK(h.mean() == Approx((1.0 + 32.5 * static_cast<double>(hour)) / 6.0));
    for (std::size_t k = 1; k < values.size(); ++k) {
        const double p = 100.0 * static_cast<double>(k + 1) / static_cast<double>(values.size());
        const auto got = static_cast<double>(h.percentile(p - 1e-9));
        const auto want = static_cast<double>(values[k]);
        INFO("p" << p << " = " << got << ", want " << want);
        CHECK(got >= want);
        CHECK(got <= want * (1.0 + 1.0 / 128.0));
    }

    histogram top;
    top.record(UINT64_MAX);
    top.record(UINT64_MAX - 1);
    CHECK(top.max() == UINT64_MAX);
    CHECK(top.min() == UINT64_MAX - 1);
    CHECK(top.percentile(50) >= UINT64_MAX - 1);
    CHECK(top.percentile(100) == UINT64_MAX);
}
