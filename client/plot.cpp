// The plots: a canvas, a panel drawer (frame, grid, ticks and their labels, axis names, curves,
// a legend on the title's line), and the figures of a run and of a sweep.
#include "plot.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "command_line.hpp"
#include "picture.hpp"
#include "plot_font.hpp"

namespace fflight::client {

namespace {

constexpr rgb8 white{255, 255, 255}, black{0, 0, 0}, grid{225, 225, 225}, grey{90, 90, 90};

struct series {
    std::string name;
    rgb8 color;
    std::vector<plot_point> points;
    bool markers = false;
};

struct panel_spec {
    std::string title, x_label, y_label;
    std::vector<series> lines;
    // A fixed x range with labelled ticks (the percentile axis); else ticks fit to the data from 0.
    std::optional<std::pair<double, double>> x_range;
    std::vector<std::pair<double, std::string>> x_ticks;
    // Vertical dashed lines under the curves, each labelled at its top (the knee).
    struct mark {
        double x;
        rgb8 color;
        std::string label;
    };
    std::vector<mark> x_marks;
};

constexpr int title_scale = 2, label_scale = 1;

// The title at the top left, the legend (a short line and the name of each curve) at the right
// of the same line, so that no curve hides under it.
void draw_heading(canvas& c, int x, int y, int w, const panel_spec& spec) {
    c.text(x + 10, y + 8, spec.title, black, title_scale);
    int right = x + w - 12;
    for (auto s = spec.lines.rbegin(); s != spec.lines.rend(); ++s) {
        const int text_w = canvas::text_width(s->name, label_scale);
        const int top = y + 8 + (canvas::text_height(title_scale) - canvas::text_height(label_scale)) / 2;
        c.text(right - text_w, top, s->name, black, label_scale);
        const int mid = top + canvas::text_height(label_scale) / 2;
        c.line(right - text_w - 22, mid, right - text_w - 6, mid, s->color, 2);
        right -= text_w + 36;
    }
}

// A panel in the rectangle (x, y, w, h) of the canvas; its frame.
plot_frame draw_panel(canvas& c, int x, int y, int w, int h, const panel_spec& spec) {
    plot_frame f;
    f.left = x + 78;
    f.right = x + w - 24;
    f.top = y + 36;
    f.bottom = y + h - 46;
    double x_hi = 0, y_hi = 0;
    for (const auto& s : spec.lines)
        for (const auto& p : s.points) {
            x_hi = std::max(x_hi, p.x);
            y_hi = std::max(y_hi, p.y);
        }
    // The y axis from 0, a little above the highest point so that a curve at the top shows.
    const axis_ticks yt = nice_ticks(0, y_hi > 0 ? 1.05 * y_hi : 1, 6);
    f.y0 = yt.lo;
    f.y1 = yt.hi;
    std::vector<std::pair<double, std::string>> xt = spec.x_ticks;
    if (spec.x_range) {
        std::tie(f.x0, f.x1) = *spec.x_range;
    } else {
        const axis_ticks t = nice_ticks(0, x_hi > 0 ? x_hi : 1, 8);
        f.x0 = t.lo;
        f.x1 = t.hi;
        for (double v : t.values) xt.emplace_back(v, tick_label(v, t.step));
    }
    draw_heading(c, x, y, w, spec);
    const int th = canvas::text_height(label_scale);
    for (double v : yt.values) {
        const int row = static_cast<int>(std::lround(f.py(v)));
        c.line(f.left, row, f.right, row, grid);
        const std::string l = tick_label(v, yt.step);
        c.text(f.left - 8 - canvas::text_width(l, label_scale), row - th / 2, l, black, label_scale);
    }
    for (const auto& [v, l] : xt) {
        const int col = static_cast<int>(std::lround(f.px(v)));
        c.line(col, f.top, col, f.bottom, grid);
        c.line(col, f.bottom, col, f.bottom + 4, black);
        c.text(col - canvas::text_width(l, label_scale) / 2, f.bottom + 8, l, black, label_scale);
    }
    c.line(f.left, f.top, f.right, f.top, black);
    c.line(f.left, f.bottom, f.right, f.bottom, black);
    c.line(f.left, f.top, f.left, f.bottom, black);
    c.line(f.right, f.top, f.right, f.bottom, black);
    c.text((f.left + f.right - canvas::text_width(spec.x_label, label_scale)) / 2, f.bottom + 26, spec.x_label, grey,
           label_scale);
    c.text(x + 10, (f.top + f.bottom + canvas::text_width(spec.y_label, label_scale)) / 2, spec.y_label, grey,
           label_scale, true);
    for (const auto& m : spec.x_marks) {
        const double col = f.px(m.x);
        c.line(col, f.top + 1, col, f.bottom - 1, m.color, 2, 6);
        c.text(static_cast<int>(col) + 6, f.top + 6, m.label, m.color, label_scale);
    }
    for (const auto& s : spec.lines) {
        for (std::size_t i = 0; i < s.points.size(); ++i) {
            const double px = f.px(s.points[i].x), py = f.py(s.points[i].y);
            if (i > 0) c.line(f.px(s.points[i - 1].x), f.py(s.points[i - 1].y), px, py, s.color, 2);
            if (s.markers) {
                const int cx = static_cast<int>(std::lround(px)), cy = static_cast<int>(std::lround(py));
                c.fill(cx - 3, cy - 3, cx + 3, cy + 3, s.color);
            }
        }
    }
    return f;
}

// A figure's title, smaller when it would not fit.
void draw_title(canvas& c, const std::string& title) {
    const int scale = canvas::text_width(title, title_scale) <= c.width() - 20 ? title_scale : 1;
    c.text(10, 10 + (canvas::text_height(title_scale) - canvas::text_height(scale)) / 2, title, black, scale);
}

std::string format(const char* fmt, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, fmt, v);
    return buf;
}

}  // namespace

canvas::canvas(int width, int height, rgb8 background)
    : width_(width), height_(height), rgb_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
    fill(0, 0, width - 1, height - 1, background);
}

rgb8 canvas::at(int x, int y) const {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return {};
    const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + x) * 3;
    return {rgb_[i], rgb_[i + 1], rgb_[i + 2]};
}

void canvas::set(int x, int y, rgb8 c) {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
    const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + x) * 3;
    rgb_[i] = c.r;
    rgb_[i + 1] = c.g;
    rgb_[i + 2] = c.b;
}

void canvas::fill(int x0, int y0, int x1, int y1, rgb8 c) {
    for (int y = std::max(y0, 0); y <= std::min(y1, height_ - 1); ++y)
        for (int x = std::max(x0, 0); x <= std::min(x1, width_ - 1); ++x) set(x, y, c);
}

void canvas::line(double x0, double y0, double x1, double y1, rgb8 c, int thickness, int dash) {
    const double dx = x1 - x0, dy = y1 - y0;
    const double length = std::max(std::abs(dx), std::abs(dy));
    if (!std::isfinite(length)) return;
    const int n = static_cast<int>(std::ceil(length));
    for (int i = 0; i <= n; ++i) {
        if (dash > 0 && (i / dash) % 2 == 1) continue;
        const double t = n ? static_cast<double>(i) / n : 0.0;
        const int x = static_cast<int>(std::lround(x0 + t * dx)), y = static_cast<int>(std::lround(y0 + t * dy));
        fill(x, y, x + thickness - 1, y + thickness - 1, c);
    }
}

void canvas::text(int x, int y, std::string_view s, rgb8 c, int scale, bool upward) {
    for (std::size_t k = 0; k < s.size(); ++k) {
        const int advance = static_cast<int>(k) * (plot_font::width + 1) * scale;
        for (int gy = 0; gy < plot_font::height; ++gy) {
            const std::uint8_t bits = plot_font::row(s[k], gy);
            for (int gx = 0; gx < plot_font::width; ++gx) {
                if (!(bits & (0x10 >> gx))) continue;
                if (upward) {  // the glyph's rows run left to right, its columns bottom to top
                    const int px = x + gy * scale, py = y - advance - (gx + 1) * scale + 1;
                    fill(px, py, px + scale - 1, py + scale - 1, c);
                } else {
                    const int px = x + advance + gx * scale, py = y + gy * scale;
                    fill(px, py, px + scale - 1, py + scale - 1, c);
                }
            }
        }
    }
}

int canvas::text_width(std::string_view s, int scale) {
    return s.empty() ? 0 : (static_cast<int>(s.size()) * (plot_font::width + 1) - 1) * scale;
}

int canvas::text_height(int scale) { return plot_font::height * scale; }

axis_ticks nice_ticks(double lo, double hi, int most) {
    if (!(hi > lo)) hi = lo + 1;
    most = std::max(most, 1);
    const double raw = (hi - lo) / most;
    const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
    axis_ticks t;
    // Less a rounding error's worth, so that a value on a step (0.3 by 0.1) stays on it.
    const auto first = [&](double step) { return std::floor(lo / step + 1e-9); };
    const auto last = [&](double step) { return std::ceil(hi / step - 1e-9); };
    for (double m : {1.0, 2.0, 5.0, 10.0}) {
        t.step = m * magnitude;
        if (last(t.step) - first(t.step) <= most) break;
    }
    const double a = first(t.step), b = last(t.step);
    t.lo = a * t.step;
    t.hi = b * t.step;
    for (double k = a; k <= b; ++k) t.values.push_back(k * t.step);
    return t;
}

std::string tick_label(double value, double step) {
    const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
    if (std::abs(value) < step * 1e-6) value = 0;  // not "-0"
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
    return buf;
}

double percentile_x(double percentile) {
    if (percentile >= 100) return std::numeric_limits<double>::infinity();
    return -std::log10(1.0 - percentile / 100.0);
}

int percentile_x_max(std::uint64_t count) {
    if (count <= 1) return 4;
    return std::clamp(static_cast<int>(std::ceil(std::log10(static_cast<double>(count)) - 1e-9)), 4, 6);
}

std::vector<std::pair<double, std::string>> percentile_ticks(int x_max) {
    std::vector<std::pair<double, std::string>> t{{percentile_x(50), "50%"}};
    for (int n = 1; n <= x_max; ++n)
        t.emplace_back(n, n == 1 ? "90%" : "99" + (n > 2 ? "." + std::string(n - 2, '9') : std::string()) + "%");
    return t;
}

std::vector<plot_point> percentile_curve(const histogram& ns, int x_max) {
    std::vector<plot_point> out;
    constexpr int per_unit = 50;
    for (int i = 0; i <= per_unit * x_max; ++i) {
        const double x = static_cast<double>(i) / per_unit;
        const double p = 100.0 * (1.0 - std::pow(10.0, -x));
        out.push_back({x, static_cast<double>(ns.percentile(p)) / 1e6});
    }
    return out;
}

double plot_frame::px(double x) const { return left + (x - x0) / (x1 - x0) * (right - left); }
double plot_frame::py(double y) const { return bottom - (y - y0) / (y1 - y0) * (bottom - top); }

figure run_figure(const std::string& title, const std::vector<bench_interval>& intervals, const histogram& corrected) {
    constexpr int width = 960, panel_h = 420, title_h = 30;
    figure f{canvas(width, title_h + 2 * panel_h, white), {}};
    draw_title(f.image, title);
    panel_spec over_time;
    over_time.title = "latency over time";
    if (!intervals.empty()) over_time.title += format(" (each %.2g s)", intervals.front().seconds);
    over_time.x_label = "time since the measurement's start (s)";
    over_time.y_label = "latency (ms, corrected)";
    // The max first: the p99 of a short interval is often its max, and shows over it.
    over_time.lines = {{"max", plot_colors::max, {}}, {"p99", plot_colors::p99, {}}, {"p50", plot_colors::p50, {}}};
    for (const auto& i : intervals) {
        if (i.jobs == 0) continue;
        const double mid = i.start_s + i.seconds / 2;
        over_time.lines[0].points.push_back({mid, i.max_ms});
        over_time.lines[1].points.push_back({mid, i.p99_ms});
        over_time.lines[2].points.push_back({mid, i.p50_ms});
    }
    if (over_time.lines[0].points.empty()) over_time.title += ": no interval measured a job";
    f.panels.push_back(draw_panel(f.image, 0, title_h, width, panel_h, over_time));

    const int x_max = percentile_x_max(corrected.count());
    panel_spec by_percentile;
    by_percentile.title = "latency by percentile";
    if (corrected.count()) by_percentile.title += format(" (%.0f jobs)", static_cast<double>(corrected.count()));
    by_percentile.x_label = "percentile (log scale of 1/(1-q))";
    by_percentile.y_label = "latency (ms, corrected)";
    by_percentile.x_range = {0.0, static_cast<double>(x_max)};
    by_percentile.x_ticks = percentile_ticks(x_max);
    if (corrected.count())
        by_percentile.lines.push_back({"latency", plot_colors::p99, percentile_curve(corrected, x_max)});
    else
        by_percentile.title += ": no job measured";
    f.panels.push_back(draw_panel(f.image, 0, title_h + panel_h, width, panel_h, by_percentile));
    return f;
}

figure sweep_figure(const std::string& title, const std::vector<sweep_point>& steps, std::optional<std::size_t> knee) {
    constexpr int width = 960, panel_h = 480, title_h = 30;
    figure f{canvas(width, title_h + panel_h, white), {}};
    draw_title(f.image, title);
    panel_spec spec;
    spec.title = "latency against throughput";
    spec.x_label = "achieved throughput (jobs/s)";
    spec.y_label = "latency (ms, corrected)";
    spec.lines = {{"p50", plot_colors::p50, {}, true}, {"p99", plot_colors::p99, {}, true}};
    for (const auto& s : steps) {
        spec.lines[0].points.push_back({s.achieved, s.p50_ms});
        spec.lines[1].points.push_back({s.achieved, s.p99_ms});
    }
    if (knee && *knee < steps.size()) {
        spec.title += format(": knee at %.6g jobs/s offered", steps[*knee].offered);
        spec.x_marks.push_back({steps[*knee].achieved, plot_colors::knee, "knee"});
    }
    f.panels.push_back(draw_panel(f.image, 0, title_h, width, panel_h, spec));
    return f;
}

void write_run_plot(const std::string& path, const bench_report& r) {
    std::string title = "fflight bench:";
    for (const auto& a : r.settings.servers) title += " " + a.to_string();
    title += r.settings.open_loop
                 ? format(", open loop at %.6g jobs/s", r.settings.rate)
                 : format(", closed loop, concurrency %.0f", static_cast<double>(r.settings.connections));
    if (r.classes.size() > 1)
        title += ", mixed jobs: " + std::to_string(r.classes.size()) + " classes, up to " + std::to_string(r.vertices) +
                 " vertices x " + std::to_string(r.lights) + " lights";
    else
        title += ", " + std::to_string(r.vertices) + " vertices x " + std::to_string(r.lights) + " lights";
    write_figure(path, run_figure(title, r.t.intervals, r.t.corrected));
}

void write_figure(const std::string& path, const figure& f) {
    save_png(path, f.image.width(), f.image.height(), f.image.rgb());
}

double default_plot_interval(double duration_s, bool by_requests) {
    if (by_requests) return 0.25;
    return std::clamp(duration_s / 50, 0.1, 10.0);
}

void check_plot_path(const std::string& path) {
    struct stat st {};
    const bool existed = ::stat(path.c_str(), &st) == 0;
    std::FILE* file = std::fopen(path.c_str(), "ab");
    if (!file) throw usage_error("bench: --plot: cannot write " + path + ": " + std::strerror(errno));
    std::fclose(file);
    if (!existed) ::unlink(path.c_str());
}

}  // namespace fflight::client
