#include "tools/reports/plot_svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace rowfeed::tools {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

std::string f(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

std::string tick_text(double v, double step) {
  char b[32];
  const int digits = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  std::snprintf(b, sizeof b, "%.*f", digits, std::abs(v) < 1e-12 ? 0.0 : v);
  return b;
}

/// A "nice" tick step (1, 2, 5 x 10^n) for about `n` ticks over the span.
double nice_step(double span, int n) {
  if (!(span > 0)) return 1;
  const double raw = span / n, p = std::pow(10.0, std::floor(std::log10(raw))), m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

std::string text(double x, double y, const std::string& s, const char* anchor = "start", int size = 12,
                 const std::string& extra = "") {
  return "<text x=\"" + f(x) + "\" y=\"" + f(y) + "\" font-size=\"" + std::to_string(size) +
         "\" text-anchor=\"" + anchor + "\"" + extra + ">" + esc(s) + "</text>\n";
}

}  // namespace

std::string render_svg(const Chart& c) {
  const double left = 110, right = 220, top = 40, gap = 50, bottom = 10;
  double h = top + bottom;
  for (const auto& p : c.panels) h += p.height_px + gap;
  const double pw = c.width_px - left - right;
  // Shared x range.
  double x0 = std::numeric_limits<double>::max(), x1 = std::numeric_limits<double>::lowest();
  for (const auto& p : c.panels) {
    for (const auto& s : p.series)
      for (const auto& [x, y] : s.points) x0 = std::min(x0, x), x1 = std::max(x1, x);
    for (const auto& b : p.bars) x0 = std::min(x0, b.x0), x1 = std::max(x1, b.x1);
  }
  if (x0 > x1) x0 = 0, x1 = 1;
  if (x1 - x0 < 1e-9) x1 = x0 + 1;
  const double xstep = nice_step(x1 - x0, 10);
  const double xa = std::floor(x0 / xstep) * xstep, xb = std::ceil(x1 / xstep) * xstep;
  auto X = [&](double x) { return left + (x - xa) / (xb - xa) * pw; };

  std::string o = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
                  f(c.width_px) + "\" height=\"" + f(h) + "\" viewBox=\"0 0 " + f(c.width_px) + " " + f(h) +
                  "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o += text(c.width_px / 2, 24, c.title, "middle", 16, " font-weight=\"bold\"");
  double y_top = top;
  for (std::size_t pi = 0; pi < c.panels.size(); ++pi) {
    const Panel& p = c.panels[pi];
    const double ph = p.height_px, yb_px = y_top + ph;
    double y0 = p.y_min, y1 = p.y_max;
    const bool lanes = !p.lanes.empty();
    if (lanes) {
      y0 = 0, y1 = static_cast<double>(p.lanes.size());
    } else if (!p.y_fixed) {
      y0 = std::numeric_limits<double>::max(), y1 = std::numeric_limits<double>::lowest();
      for (const auto& s : p.series) {
        for (const auto& [x, y] : s.points) y0 = std::min(y0, y), y1 = std::max(y1, y);
        for (const auto& [lo, hi] : s.y_err) y0 = std::min(y0, lo), y1 = std::max(y1, hi);
      }
      for (const auto& r : p.refs) y0 = std::min(y0, r.y), y1 = std::max(y1, r.y);
      if (y0 > y1) y0 = 0, y1 = 1;
      if (y1 - y0 < 1e-9) y0 -= 1, y1 += 1;
      const double pad = 0.05 * (y1 - y0);
      y0 -= pad, y1 += pad;
    }
    const double ystep = lanes ? 1 : nice_step(y1 - y0, 5);
    if (!lanes) y0 = std::floor(y0 / ystep) * ystep, y1 = std::ceil(y1 / ystep) * ystep;
    auto Y = [&](double y) { return yb_px - (y - y0) / (y1 - y0) * ph; };
    o += "<rect x=\"" + f(left) + "\" y=\"" + f(y_top) + "\" width=\"" + f(pw) + "\" height=\"" + f(ph) +
         "\" fill=\"none\" stroke=\"#000\"/>\n";
    // Grid and ticks.
    for (double x = xa; x <= xb + 1e-9; x += xstep) {
      o += "<line x1=\"" + f(X(x)) + "\" y1=\"" + f(y_top) + "\" x2=\"" + f(X(x)) + "\" y2=\"" + f(yb_px) +
           "\" stroke=\"#e4e4e4\"/>\n";
      o += text(X(x), yb_px + 15, tick_text(x, xstep), "middle", 11);
    }
    if (lanes) {
      for (std::size_t i = 0; i < p.lanes.size(); ++i)
        o += text(left - 6, Y(y1 - static_cast<double>(i) - 0.5) + 4, p.lanes[i], "end", 11);
    } else {
      for (double y = y0; y <= y1 + 1e-9; y += ystep) {
        o += "<line x1=\"" + f(left) + "\" y1=\"" + f(Y(y)) + "\" x2=\"" + f(left + pw) + "\" y2=\"" + f(Y(y)) +
             "\" stroke=\"#e4e4e4\"/>\n";
        o += text(left - 6, Y(y) + 4, tick_text(y, ystep), "end", 11);
      }
      const double lx = left - 58;
      o += text(lx, y_top + ph / 2, p.y_label, "middle", 12,
                " transform=\"rotate(-90 " + f(lx) + " " + f(y_top + ph / 2) + ")\"");
    }
    for (const auto& b : p.bars) {
      const double yt = Y(y1 - b.lane) + 3, bh = ph / (y1 - y0) - 6;
      o += "<rect x=\"" + f(X(b.x0)) + "\" y=\"" + f(yt) + "\" width=\"" + f(std::max(1.0, X(b.x1) - X(b.x0))) +
           "\" height=\"" + f(bh) + "\" fill=\"" + b.colour + "\"/>\n";
      if (!b.text.empty()) o += text(X(b.x1) + 4, yt + bh / 2 + 4, b.text, "start", 10);
    }
    for (const auto& r : p.refs) {
      o += "<line x1=\"" + f(left) + "\" y1=\"" + f(Y(r.y)) + "\" x2=\"" + f(left + pw) + "\" y2=\"" + f(Y(r.y)) +
           "\" stroke=\"" + r.colour + "\" stroke-dasharray=\"2 3\"/>\n";
      o += text(left + pw + 4, Y(r.y) + 4, r.label, "start", 11, " fill=\"" + r.colour + "\"");
    }
    double ly = y_top + 14;
    for (const auto& s : p.series) {
      for (std::size_t i = 0; i < s.y_err.size() && i < s.points.size(); ++i) {
        const double x = X(s.points[i].first), lo = Y(s.y_err[i].first), hi = Y(s.y_err[i].second);
        const std::string stroke = "\" stroke=\"" + s.colour + "\" stroke-width=\"1.2\"/>\n";
        o += "<g class=\"error-bar\"><line x1=\"" + f(x) + "\" y1=\"" + f(lo) + "\" x2=\"" + f(x) + "\" y2=\"" + f(hi) +
             stroke;
        for (const double yc : {lo, hi})
          o += "<line x1=\"" + f(x - 4) + "\" y1=\"" + f(yc) + "\" x2=\"" + f(x + 4) + "\" y2=\"" + f(yc) + stroke;
        o += "</g>\n";
      }
      if (s.markers) {
        for (const auto& [x, y] : s.points)
          o += "<circle cx=\"" + f(X(x)) + "\" cy=\"" + f(Y(y)) + "\" r=\"4\" fill=\"" +
               (s.dashed ? std::string("none") : s.colour) + "\" stroke=\"" + s.colour + "\" stroke-width=\"1.5\"/>\n";
      } else if (!s.points.empty()) {
        o += "<polyline fill=\"none\" stroke=\"" + s.colour + "\" stroke-width=\"1.6\"" +
             (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + " points=\"";
        for (const auto& [x, y] : s.points) o += f(X(x)) + "," + f(Y(y)) + " ";
        o += "\"/>\n";
      }
      if (!s.label.empty()) {
        if (s.markers)
          o += "<circle cx=\"" + f(left + pw + 17) + "\" cy=\"" + f(ly - 4) + "\" r=\"4\" fill=\"" +
               (s.dashed ? std::string("none") : s.colour) + "\" stroke=\"" + s.colour + "\" stroke-width=\"1.5\"/>\n";
        else
          o += "<line x1=\"" + f(left + pw + 8) + "\" y1=\"" + f(ly - 4) + "\" x2=\"" + f(left + pw + 26) +
               "\" y2=\"" + f(ly - 4) + "\" stroke=\"" + s.colour + "\" stroke-width=\"2\"" +
               (s.dashed ? " stroke-dasharray=\"4 3\"" : "") + "/>\n";
        o += text(left + pw + 30, ly, s.label, "start", 11);
        ly += 16;
      }
    }
    if (pi + 1 == c.panels.size()) o += text(left + pw / 2, yb_px + 36, c.x_label, "middle", 12);
    y_top = yb_px + gap;
  }
  o += "</svg>\n";
  return o;
}

std::string render_grid_svg(const std::string& title, const std::vector<std::string>& block_titles, int rows,
                            int columns, const std::vector<std::vector<std::string>>& colours,
                            const std::vector<std::pair<std::string, std::string>>& legend) {
  const double cell = 22, left = 60, top = 74, gap = 40;
  const double block_w = columns * cell;
  const double w = left + static_cast<double>(colours.size()) * (block_w + gap) + 160;
  const double h = top + rows * cell + 60;
  std::string o = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
                  f(w) + "\" height=\"" + f(h) + "\" viewBox=\"0 0 " + f(w) + " " + f(h) +
                  "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o += text(w / 2, 24, title, "middle", 16, " font-weight=\"bold\"");
  for (std::size_t b = 0; b < colours.size(); ++b) {
    const double bx = left + static_cast<double>(b) * (block_w + gap);
    o += text(bx + block_w / 2, top - 26, b < block_titles.size() ? block_titles[b] : "", "middle", 12);
    for (int c = 0; c < columns; ++c) o += text(bx + c * cell + cell / 2, top - 6, std::to_string(c), "middle", 9);
    for (int r = 0; r < rows; ++r) {
      if (b == 0) o += text(left - 8, top + r * cell + cell / 2 + 4, "row " + std::to_string(r), "end", 10);
      for (int c = 0; c < columns; ++c) {
        const auto i = static_cast<std::size_t>(r * columns + c);
        const std::string& col = i < colours[b].size() ? colours[b][i] : "#fff";
        o += "<rect x=\"" + f(bx + c * cell) + "\" y=\"" + f(top + r * cell) + "\" width=\"" + f(cell - 2) +
             "\" height=\"" + f(cell - 2) + "\" fill=\"" + col + "\" stroke=\"#555\" stroke-width=\"0.5\"/>\n";
      }
    }
  }
  double ly = top + 10;
  const double lx = w - 150;
  for (const auto& [col, name] : legend) {
    o += "<rect x=\"" + f(lx) + "\" y=\"" + f(ly - 10) + "\" width=\"12\" height=\"12\" fill=\"" + col +
         "\" stroke=\"#555\" stroke-width=\"0.5\"/>\n";
    o += text(lx + 18, ly, name, "start", 11);
    ly += 18;
  }
  o += text(left, h - 20, "columns: claws across the tray; rows: picked in order along the horizontal axis", "start", 11);
  o += "</svg>\n";
  return o;
}

}  // namespace rowfeed::tools
