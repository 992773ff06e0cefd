// fflight bench --plot without a server (plot.hpp): the ticks and the percentile axis as pure
// functions, the font's glyphs on a canvas, the curves' pixels where the data puts them, and the
// PNG read back by libpng. Linked into test_client.
#include <algorithm>
#include <bitset>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <png.h>
#include <catch2/catch.hpp>

#include "command_line.hpp"
#include "plot.hpp"
#include "plot_font.hpp"
#include "test_support.hpp"

using namespace fflight;
using namespace fflight::client;

namespace {

constexpr rgb8 background{255, 255, 255};

bool is_curve(rgb8 c) { return c == plot_colors::p50 || c == plot_colors::p99 || c == plot_colors::max; }

// Intervals of `seconds` each, every one `ms` at p50, p99 and max.
std::vector<bench_interval> constant_intervals(int n, double seconds, double ms) {
    std::vector<bench_interval> out;
    for (int i = 0; i < n; ++i) {
        bench_interval b;
        b.start_s = i * seconds;
        b.seconds = seconds;
        b.jobs = 100;
        b.jobs_per_s = 100 / seconds;
        b.p50_ms = b.p99_ms = b.max_ms = ms;
        out.push_back(b);
    }
    return out;
}

histogram constant_histogram(std::uint64_t count, std::uint64_t ns) {
    histogram h;
    for (std::uint64_t i = 0; i < count; ++i) h.record(ns);
    return h;
}

// The columns of `frame` between data x `from` and `to` whose pixel at data y `y` is a curve's.
int curve_columns(const figure& f, const plot_frame& frame, double from, double to, double y) {
    const int row = static_cast<int>(std::lround(frame.py(y)));
    int n = 0;
    for (int col = static_cast<int>(std::ceil(frame.px(from))); col <= static_cast<int>(frame.px(to)); ++col)
        n += is_curve(f.image.at(col, row));
    return n;
}

}  // namespace

TEST_CASE("plot ticks: steps of 1, 2 or 5 times a power of ten covering the data, labels to the step",
          "[client][plot]") {
    for (const auto& [lo, hi, most] : std::vector<std::tuple<double, double, int>>{
             {0, 10.5, 6}, {0, 1, 8}, {0, 0.0042, 6}, {3, 97, 8}, {0, 123456, 6}, {-7, 13, 5}, {0.3, 0.9, 6}}) {
        INFO(lo << " to " << hi << ", at most " << most << " steps");
        const axis_ticks t = nice_ticks(lo, hi, most);
        const double magnitude = std::pow(10.0, std::floor(std::log10(t.step) + 1e-9));
        const double mantissa = t.step / magnitude;
        CHECK((std::abs(mantissa - 1) < 1e-9 || std::abs(mantissa - 2) < 1e-9 || std::abs(mantissa - 5) < 1e-9));
        const double rounding = t.step * 1e-9;  // 3 * 0.1 is 0.30000000000000004
        CHECK(t.lo <= lo + rounding);
        CHECK(t.hi >= hi - rounding);
        CHECK(t.lo > lo - t.step);  // widened by less than a step at each end
        CHECK(t.hi < hi + t.step);
        REQUIRE(t.values.size() >= 2);
        CHECK(t.values.size() - 1 <= static_cast<std::size_t>(most));  // 1, 2 and 5 always fit these
        CHECK(t.values.front() == Approx(t.lo));
        CHECK(t.values.back() == Approx(t.hi));
        for (std::size_t i = 1; i < t.values.size(); ++i) CHECK(t.values[i] - t.values[i - 1] == Approx(t.step));
        // The next smaller step of the 1-2-5 series would take more than `most` steps.
        const double smaller = mantissa > 1.5 ? (mantissa > 3 ? 2 : 1) * magnitude : 0.5 * magnitude;
        CHECK(std::ceil(hi / smaller - 1e-9) - std::floor(lo / smaller + 1e-9) > most);
    }
    const axis_ticks tenths = nice_ticks(0.3, 0.9, 6);  // values on a step stay on it: 0.3, not 0.2
    CHECK(tenths.step == Approx(0.1));
    CHECK(tenths.lo == Approx(0.3));
    CHECK(tenths.hi == Approx(0.9));
    CHECK(nice_ticks(5, 5).hi > 5);  // an empty range still makes an axis

    CHECK(tick_label(0.3, 0.1) == "0.3");
    CHECK(tick_label(1500, 500) == "1500");
    CHECK(tick_label(0.002, 0.001) == "0.002");
    CHECK(tick_label(-1e-17, 0.1) == "0.0");
    CHECK(tick_label(12, 2) == "12");
}

TEST_CASE("plot percentile axis: log10(1/(1-q)), ticks labelled 50% to 99.99% and beyond for many values",
          "[client][plot]") {
    CHECK(percentile_x(0) == 0);
    CHECK(percentile_x(90) == Approx(1));
    CHECK(percentile_x(99) == Approx(2));
    CHECK(percentile_x(99.99) == Approx(4));
    CHECK(std::isinf(percentile_x(100)));

    CHECK(percentile_x_max(0) == 4);
    CHECK(percentile_x_max(10000) == 4);
    CHECK(percentile_x_max(100001) == 6);  // 10^5 < n: the 99.999% is a value of its own
    CHECK(percentile_x_max(1000000) == 6);
    CHECK(percentile_x_max(1000000000) == 6);

    const auto ticks = percentile_ticks(5);
    std::vector<std::string> labels;
    for (const auto& [x, label] : ticks) {
        labels.push_back(label);
        // Each label names the percentile at its x.
        REQUIRE(label.back() == '%');
        const double p = std::strtod(label.c_str(), nullptr);
        CHECK(percentile_x(p) == Approx(x));
    }
    CHECK(labels == std::vector<std::string>{"50%", "90%", "99%", "99.9%", "99.99%", "99.999%"});

    // The curve: the histogram's own percentiles, from 0 to the axis' end, never falling.
    histogram h;
    for (std::uint64_t i = 1; i <= 10000; ++i) h.record(i * 1000);  // 1 us to 10 ms
    const auto curve = percentile_curve(h, 4);
    REQUIRE(curve.size() == 201);
    CHECK(curve.front().x == 0);
    CHECK(curve.back().x == Approx(4));
    for (std::size_t i = 0; i < curve.size(); ++i) {
        const double p = 100 * (1 - std::pow(10.0, -curve[i].x));
        CHECK(curve[i].y == static_cast<double>(h.percentile(p)) / 1e6);
        if (i > 0) CHECK(curve[i].y >= curve[i - 1].y);
    }
}

TEST_CASE("plot font: a glyph's pixels on the canvas, across and turned upward", "[client][plot]") {
    for (char c = plot_font::first; c <= plot_font::last; ++c) {
        INFO("'" << c << "'");
        std::size_t bits = 0;
        for (int y = 0; y < plot_font::height; ++y) bits += std::bitset<8>(plot_font::row(c, y)).count();
        if (c == ' ')
            CHECK(bits == 0);
        else
            CHECK(bits > 0);  // every printable character draws something
    }
    canvas across(40, 40, background), upward(40, 40, background);
    const rgb8 ink{0, 0, 0};
    across.text(3, 5, "4", ink, 2);
    upward.text(5, 30, "4", ink, 2, true);
    for (int gy = 0; gy < plot_font::height; ++gy)
        for (int gx = 0; gx < plot_font::width; ++gx) {
            const bool set = plot_font::row('4', gy) & (0x10 >> gx);
            // Each font pixel a 2x2 block: across at (3 + 2 gx, 5 + 2 gy); upward, the glyph's row
            // to the right and its column upward from the bottom-left corner (5, 30).
            CHECK((across.at(3 + 2 * gx, 5 + 2 * gy) == ink) == set);
            CHECK((across.at(4 + 2 * gx, 6 + 2 * gy) == ink) == set);
            CHECK((upward.at(5 + 2 * gy, 30 - 2 * gx) == ink) == set);
            CHECK((upward.at(6 + 2 * gy, 29 - 2 * gx) == ink) == set);
        }
    CHECK(canvas::text_width("p99", 2) == (3 * 6 - 1) * 2);
    CHECK(canvas::text_height(2) == 14);
}

TEST_CASE("plot of a run: a constant latency draws a horizontal line at its row in both panels", "[client][plot]") {
    const double ms = 7.5;
    const auto intervals = constant_intervals(20, 0.5, ms);
    const histogram h = constant_histogram(5000, static_cast<std::uint64_t>(ms * 1e6));
    const figure f = run_figure("fflight bench", intervals, h);
    REQUIRE(f.panels.size() == 2);
    const plot_frame& time = f.panels[0];
    const plot_frame& dist = f.panels[1];
    CHECK(time.bottom < dist.top);  // stacked, time over the distribution

    // Over time: from the first interval's middle to the last's, at the row of 7.5 ms.
    const double first = 0.25, last = 9.75;
    const int width = static_cast<int>(time.px(last)) - static_cast<int>(std::ceil(time.px(first))) + 1;
    CHECK(curve_columns(f, time, first, last, ms) == width);
    CHECK(time.x0 <= 0);
    CHECK(time.x1 >= 10);
    // The y axis' range holds the line with room above it, and nothing is drawn off its row.
    CHECK(time.py(ms) > time.top + 2);
    for (int off : {-6, 5}) CHECK(curve_columns(f, time, first, last, ms + off / (time.py(0) - time.py(1))) == 0);

    // By percentile: every percentile is 7.5 ms (within the histogram's 1/128), along the whole axis.
    const double at = static_cast<double>(h.percentile(50)) / 1e6;
    CHECK(at == Approx(ms).epsilon(1.0 / 128));
    CHECK(dist.x0 == 0);
    CHECK(dist.x1 == percentile_x_max(h.count()));
    const int dist_width = static_cast<int>(dist.px(dist.x1)) - static_cast<int>(std::ceil(dist.px(0))) + 1;
    CHECK(curve_columns(f, dist, 0, dist.x1, at) == dist_width);
}

TEST_CASE("plot of a sweep: markers at each step's throughput and latency, the knee marked", "[client][plot]") {
    const std::vector<sweep_point> steps = {{100, 99, 1, 2}, {200, 198, 1.5, 3}, {300, 240, 20, 80}};
    const figure f = sweep_figure("sweep", steps, 1);
    REQUIRE(f.panels.size() == 1);
    const plot_frame& p = f.panels[0];
    CHECK(p.x1 >= 240);
    CHECK(p.y1 >= 80);
    for (const auto& s : steps) {
        const int col = static_cast<int>(std::lround(p.px(s.achieved)));
        CHECK(f.image.at(col, static_cast<int>(std::lround(p.py(s.p50_ms)))) == plot_colors::p50);
        CHECK(f.image.at(col, static_cast<int>(std::lround(p.py(s.p99_ms)))) == plot_colors::p99);
    }
    // The knee's dashed line, under the markers: at its column, in the knee's color, over much of
    // the height.
    const int knee_col = static_cast<int>(std::lround(p.px(steps[1].achieved)));
    int knee_pixels = 0;
    for (int row = p.top; row <= p.bottom; ++row) knee_pixels += f.image.at(knee_col, row) == plot_colors::knee;
    CHECK(knee_pixels > (p.bottom - p.top) / 3);
    // Without a knee, none.
    const figure none = sweep_figure("sweep", steps, std::nullopt);
    int none_pixels = 0;
    for (int row = p.top; row <= p.bottom; ++row) none_pixels += none.image.at(knee_col, row) == plot_colors::knee;
    CHECK(none_pixels == 0);
}

TEST_CASE("plot PNG: libpng reads back the figure's size and pixels", "[client][plot]") {
    test::temp_dir dir("fflight_plot");
    const figure f = run_figure("fflight bench", constant_intervals(4, 1, 3), constant_histogram(100, 3000000));
    const std::string path = dir.file("run.png");
    write_figure(path, f);

    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&image, path.c_str()) != 0);
    image.format = PNG_FORMAT_RGB;
    CHECK(image.width == static_cast<png_uint_32>(f.image.width()));
    CHECK(image.height == static_cast<png_uint_32>(f.image.height()));
    std::vector<std::uint8_t> pixels(PNG_IMAGE_SIZE(image));
    REQUIRE(png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr) != 0);
    CHECK(pixels == f.image.rgb());

    CHECK_THROWS_WITH(write_figure(dir.file("no/such/dir.png"), f),
                      Catch::Contains("cannot write") && Catch::Contains("No such file or directory"));
    CHECK_THROWS_AS(check_plot_path(dir.file("no/such/dir.png")), usage_error);
    check_plot_path(dir.file("fresh.png"));  // writable, and not left behind
    CHECK_FALSE(std::filesystem::exists(dir.file("fresh.png")));
}

TEST_CASE("plot: --plot's default interval, a fiftieth of the run within 0.1 s to 10 s", "[client][plot]") {
    CHECK(default_plot_interval(10, false) == Approx(10.0 / 50));
    CHECK(default_plot_interval(1, false) == 0.1);
    CHECK(default_plot_interval(3600, false) == 10);
    CHECK(default_plot_interval(10, true) == 0.25);
}
