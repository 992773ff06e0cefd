// fflight bench's plots (--plot FILE.png), drawn without a plotting library: a canvas of RGB
// pixels, lines, the 5x7 font of plot_font.hpp, axes with "nice" ticks, written as a PNG by
// libpng (picture.hpp's save_png).
//
// A single run: two panels, the latency over time (p50, p99 and max of each --interval) and the
// percentile distribution as HdrHistogram plots it (x: log10(1/(1-q)) of the quantile q, labelled
// 50%, 90%, 99%, 99.9%, ...; y: the corrected latency in ms). A rate sweep: its steps' p50 and p99
// against their achieved throughput, the knee marked.
//
// The pieces a test checks without a server are pure: the ticks, the percentile axis and curve,
// and each panel's mapping from data to pixels (plot_frame), which a figure returns beside its
// picture.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bench_report.hpp"
#include "fflight/report_codec.hpp"
#include "histogram.hpp"

namespace fflight::client {

struct rgb8 {
    std::uint8_t r = 0, g = 0, b = 0;
    bool operator==(const rgb8&) const = default;
};

// An RGB picture, row 0 at the top; drawing outside it is clipped.
class canvas {
  public:
    canvas(int width, int height, rgb8 background);

    int width() const { return width_; }
    int height() const { return height_; }
    rgb8 at(int x, int y) const;
    void set(int x, int y, rgb8 c);
    void fill(int x0, int y0, int x1, int y1, rgb8 c);  // the rectangle, corners included
    // Through the pixels nearest the line, each widened to `thickness` pixels right and down;
    // `dash` > 0: drawn `dash` pixels, skipped `dash` pixels.
    void line(double x0, double y0, double x1, double y1, rgb8 c, int thickness = 1, int dash = 0);
    // Text with its top-left corner at (x, y), each font pixel `scale` pixels square; `upward`:
    // turned a quarter counterclockwise, (x, y) its bottom-left corner, reading bottom to top.
    void text(int x, int y, std::string_view s, rgb8 c, int scale = 1, bool upward = false);
    static int text_width(std::string_view s, int scale = 1);
    static int text_height(int scale = 1);
    const std::vector<std::uint8_t>& rgb() const { return rgb_; }

  private:
    int width_, height_;
    std::vector<std::uint8_t> rgb_;
};

// An axis' ticks for data in [lo, hi]: the smallest step of 1, 2 or 5 times a power of ten that
// makes at most `most` steps (the next power of ten when none does, a step or two more), and the
// range widened to whole steps.
struct axis_ticks {
    double lo = 0, hi = 1, step = 1;
    std::vector<double> values;  // lo, lo + step, ..., hi
};
axis_ticks nice_ticks(double lo, double hi, int most = 8);
// A tick's label with the decimals its step needs: (0.3, 0.1) "0.3", (1500, 500) "1500".
std::string tick_label(double value, double step);

// The percentile plot's x axis: log10(1 / (1 - p/100)) of the percentile p (0 at 0%, 1 at 90%,
// 2 at 99%); infinite at 100%.
double percentile_x(double percentile);
// The axis' end for `count` values: 4 (99.99%) at least, up to 6 (99.9999%) for a million values.
int percentile_x_max(std::uint64_t count);
// Its labelled ticks up to `x_max`: 50%, 90%, 99%, 99.9%, ...
std::vector<std::pair<double, std::string>> percentile_ticks(int x_max);

struct plot_point {
    double x = 0, y = 0;
};
// The percentile curve of a histogram of nanoseconds: the latency in ms at every x from 0 to
// x_max by 1/50.
std::vector<plot_point> percentile_curve(const histogram& ns, int x_max);

// A panel's plot area in pixels (edges included) and the range of data it shows.
struct plot_frame {
    int left = 0, top = 0, right = 0, bottom = 0;
    double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
    double px(double x) const;  // the column of x
    double py(double y) const;  // the row of y
};

struct figure {
    canvas image;
    std::vector<plot_frame> panels;  // top to bottom
};

// The curves' colors.
namespace plot_colors {
inline constexpr rgb8 p50{31, 119, 180}, p99{255, 127, 14}, max{214, 39, 40}, knee{44, 160, 44};
}

// One step of a rate sweep, as its plot shows it.
struct sweep_point {
    double offered = 0, achieved = 0;  // jobs/s
    double p50_ms = 0, p99_ms = 0;
};

// A single run: the latency of each interval over time (intervals without a job left out) above
// the percentile distribution of `corrected` (ns).
figure run_figure(const std::string& title, const std::vector<bench_interval>& intervals, const histogram& corrected);
// A sweep: p50 and p99 against the achieved throughput, the knee (an index into `steps`) marked.
figure sweep_figure(const std::string& title, const std::vector<sweep_point>& steps, std::optional<std::size_t> knee);
// Throws std::runtime_error "cannot write PATH: <reason>".
void write_figure(const std::string& path, const figure& f);
// --plot of a single run: its run_figure, titled with its servers, loop and job.
void write_run_plot(const std::string& path, const bench_report& r);

// --plot's interval when --interval is not given: a fiftieth of the run's duration, from 0.1 s to
// 10 s; 0.25 s for a run of --requests, whose length is not known.
double default_plot_interval(double duration_s, bool by_requests);
// Throws usage_error "bench: --plot: cannot write PATH: <reason>" unless PATH can be written
// (checked before the run; a file that was not there is not left behind).
void check_plot_path(const std::string& path);

}  // namespace fflight::client
