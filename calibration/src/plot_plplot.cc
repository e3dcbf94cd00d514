// The calibration's plots (the convergence of the paper's Fig. 3 and the profile along nu),
// drawn with PLplot [Irwin et al., plplot.org] on its Cairo memory device and written through
// the render plugin's PNG writer (atomically). PLplot keeps global state: the plots are drawn
// on the calling thread, one stream at a time (a mutex).
#include <plplot.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "pliant/calibration/calibrate.h"
#include "pliant/calibration/profile.h"
#include "pliant/core/error.h"
#include "pliant/render/image.h"
#include "pliant/render/image_io.h"

namespace pliant::calibration {

namespace {

std::mutex& PlplotMutex() {
  static std::mutex m;
  return m;
}

// Colour map 0 for a white page: 0 background, 1 black (axes, text), then the data colours.
void SetColours() {
  plscol0(0, 255, 255, 255);
  plscol0(1, 0, 0, 0);
  plscol0(2, 0, 90, 200);    // blue
  plscol0(3, 200, 60, 30);   // red
  plscol0(4, 40, 150, 40);   // green
  plscol0(5, 150, 60, 170);  // purple
  plscol0(6, 230, 140, 0);   // orange
  plscol0(7, 150, 150, 150); // grey
  plscol0(8, 205, 225, 240); // pale blue (bands)
}

// One PLplot stream on the Cairo memory device; the picture is copied out on Write().
class Canvas {
 public:
  Canvas(int width, int height) : width_(width), height_(height), rgba_(4u * width * height, 255) {
    // The memory device must exist: PLplot exits the process when plinit cannot find its
    // device, so the name is looked up first.
    const char* menu_storage[128];
    const char* name_storage[128];
    const char** menu = menu_storage;
    const char** names = name_storage;
    int count = 128;  // in: the arrays' size; out: the devices
    plgDevs(&menu, &names, &count);
    bool found = false;
    for (int i = 0; i < count; ++i) found = found || std::strcmp(names[i], "memcairo") == 0;
    PLIANT_CHECK_INPUT(found, core::SourceLocation{},
                       "PLplot has no 'memcairo' device: install plplot-driver-cairo "
                       "(scripts/install-deps.sh)");
    plmkstrm(&stream_);
    plsdev("memcairo");
    plsmema(width, height, rgba_.data());
    SetColours();
    plinit();
    plfontld(1);
    pladv(0);
  }
  ~Canvas() {
    if (!ended_) {
      plsstrm(stream_);
      plend1();
    }
  }
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  /// Ends the stream (which flushes the drawing into the buffer) and writes the picture.
  void Write(const std::filesystem::path& png) {
    plsstrm(stream_);
    plend1();
    ended_ = true;
    render::Image8 out(width_, height_, 3);
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const std::uint8_t* p = &rgba_[4u * (static_cast<std::size_t>(y) * width_ + x)];
        std::uint8_t* q = out.at(x, y);
        q[0] = p[0];
        q[1] = p[1];
        q[2] = p[2];
      }
    render::WritePng(png.string(), out);
  }

 private:
  int width_, height_;
  std::vector<std::uint8_t> rgba_;
  PLINT stream_ = 0;
  bool ended_ = false;
};

// Axis limits with a margin, never empty.
void Limits(const std::vector<double>& v, double* lo, double* hi, double pad = 0.05) {
  *lo = HUGE_VAL;
  *hi = -HUGE_VAL;
  for (double x : v)
    if (std::isfinite(x)) *lo = std::min(*lo, x), *hi = std::max(*hi, x);
  if (!(*lo <= *hi)) *lo = 0, *hi = 1;
  if (*hi - *lo < 1e-12 * std::max(1.0, std::abs(*hi))) {
    const double d = std::max(1e-12, 0.01 * std::abs(*hi));
    *lo -= d;
    *hi += d;
  }
  const double m = pad * (*hi - *lo);
  *lo -= m;
  *hi += m;
}

void Line(const std::vector<double>& x, const std::vector<double>& y, int colour, int style,
          double width) {
  if (x.size() == 1) {  // a start of one iteration: a marker
    plcol0(colour);
    plpoin(1, x.data(), y.data(), 17);
  }
  if (x.size() < 2) return;
  plcol0(colour);
  pllsty(style);
  plwidth(width);
  plline(static_cast<PLINT>(x.size()), x.data(), y.data());
  pllsty(1);
  plwidth(1);
}

// A legend entry at viewport-relative position (fx, fy): a short line and its text.
void LegendEntry(double fx, double fy, int colour, int style, const std::string& text) {
  PLFLT x0, x1, y0, y1;
  plgvpw(&x0, &x1, &y0, &y1);
  const double lx = x0 + fx * (x1 - x0), ly = y0 + fy * (y1 - y0);
  const double len = 0.05 * (x1 - x0);
  std::vector<double> xs = {lx, lx + len}, ys = {ly, ly};
  Line(xs, ys, colour, style, 2);
  plcol0(1);
  plptex(lx + 1.3 * len, ly, 1, 0, 0, text.c_str());
}

}  // namespace

void WriteConvergencePlot(const std::vector<SimplexTraceRow>& trace,
                          const std::vector<FitParameter>& parameters, int starts,
                          const std::filesystem::path& png) {
  const std::lock_guard<std::mutex> lock(PlplotMutex());
  const int panels = static_cast<int>(parameters.size()) + 1;
  Canvas canvas(1000, 260 + 210 * panels);
  plschr(0, 0.8);
  int max_iteration = 2;
  for (const auto& r : trace) max_iteration = std::max(max_iteration, r.iteration + 1);
  plsyax(6, 0);  // plain numbers on the y axes, no common exponent
  const double left = 0.12, right = 0.97, top = 0.95, bottom = 0.07, gap = 0.03;
  const double height = (top - bottom - gap * (panels - 1)) / panels;
  auto panel = [&](int k) {
    const double y1 = top - k * (height + gap);
    plvpor(left, right, y1 - height, y1);
  };
  const int start_colour[5] = {2, 3, 4, 5, 6};
  // One panel per fitted field: the best vertex's value per iteration and start.
  for (int k = 0; k < static_cast<int>(parameters.size()); ++k) {
    const FitParameter& p = parameters[k];
    // A log axis for a log-scaled field whose trace spans more than a decade (PLplot labels
    // the decades only).
    double v_lo = HUGE_VAL, v_hi = -HUGE_VAL;
    for (const auto& r : trace)
      if (r.best_u.size() > k) {
        const double v = p.FromUnit(std::clamp(r.best_u[k], 0.0, 1.0));
        v_lo = std::min(v_lo, v);
        v_hi = std::max(v_hi, v);
      }
    const bool log = p.scale == ParameterScale::kLog && v_lo > 0 && v_hi > 10 * v_lo;
    std::vector<double> all;
    for (const auto& r : trace)
      if (r.best_u.size() > k) {
        const double v = p.FromUnit(std::clamp(r.best_u[k], 0.0, 1.0));
        all.push_back(log ? std::log10(v) : v);
      }
    double lo, hi;
    Limits(all, &lo, &hi);
    panel(k);
    plcol0(1);
    plwind(0, max_iteration, lo, hi);
    plbox("bcst", 0, 0, log ? "bcnstlv" : "bcnstv", 0, 0);
    plmtex("l", 6.5, 0.5, 0.5, p.path.c_str());
    for (int s = 0; s < starts; ++s) {
      std::vector<double> x, y;
      for (const auto& r : trace)
        if (r.start == s && r.best_u.size() > k) {
          const double v = p.FromUnit(std::clamp(r.best_u[k], 0.0, 1.0));
          x.push_back(r.iteration);
          y.push_back(log ? std::log10(v) : v);
        }
      Line(x, y, start_colour[s % 5], 1 + (s / 5) % 8, 2);
    }
    if (k == 0) {
      plcol0(1);
      plmtex("t", 2.6, 0.5, 0.5,
             "Convergence per start: the best vertex, and e of the simplex's vertices");
    }
  }
  // The error panel: best (solid), intermediate (dashed), worst (dotted) per start; a log
  // axis when the values span more than a decade.
  double e_min = HUGE_VAL, e_max = 0;
  for (const auto& r : trace)
    for (double v : {r.best, r.intermediate, r.worst})
      if (v > 0 && v < 1e299) e_min = std::min(e_min, v), e_max = std::max(e_max, v);
  const bool log_e = e_min > 0 && e_max > 10 * e_min;
  auto ey = [&](double v) { return log_e ? std::log10(std::max(v, 1e-300)) : v; };
  std::vector<double> all;
  for (const auto& r : trace)
    for (double v : {r.best, r.intermediate, r.worst})
      if (v > 0 && v < 1e299) all.push_back(ey(v));
  double lo, hi;
  Limits(all, &lo, &hi);
  panel(panels - 1);
  plcol0(1);
  plwind(0, max_iteration, lo, hi);
  plbox("bcnst", 0, 0, log_e ? "bcnstlv" : "bcnstv", 0, 0);
  plmtex("l", 6.5, 0.5, 0.5, "e (m^2)");
  plmtex("b", 2.8, 0.5, 0.5, "iteration (objective calls of the start)");
  for (int s = 0; s < starts; ++s) {
    std::vector<double> x, yb, yi, yw;
    for (const auto& r : trace)
      if (r.start == s && r.best > 0 && r.worst < 1e299) {
        x.push_back(r.iteration);
        yb.push_back(ey(r.best));
        yi.push_back(ey(r.intermediate));
        yw.push_back(ey(r.worst));
      }
    const int c = start_colour[s % 5];
    Line(x, yw, c, 3, 1);
    Line(x, yi, c, 2, 1);
    Line(x, yb, c, 1, 2);
  }
  LegendEntry(0.62, 0.88, 1, 1, "best");
  LegendEntry(0.62, 0.78, 1, 2, "intermediate");
  LegendEntry(0.62, 0.68, 1, 3, "worst");
  for (int s = 0; s < std::min(starts, 5); ++s) {
    char label[32];
    std::snprintf(label, sizeof label, "start %d", s + 1);
    LegendEntry(0.82, 0.88 - 0.1 * s, start_colour[s], 1, label);
  }
  canvas.Write(png);
}

void WriteProfilePlot(const NuProfile& profile, const std::filesystem::path& png) {
  const std::lock_guard<std::mutex> lock(PlplotMutex());
  Canvas canvas(1000, 760);
  plschr(0, 0.85);
  plsyax(6, 0);
  const auto& pts = profile.points;
  std::vector<double> nu, rise, young, all_nu;
  for (const auto& p : pts) {
    nu.push_back(p.nu);
    rise.push_back(p.error - profile.least_error);
    young.push_back(p.young);
  }
  const double increment = profile.threshold - profile.least_error;
  double nu0, nu1;
  Limits(nu, &nu0, &nu1, 0.02);
  double d_hi = 2 * increment;
  for (double r : rise) d_hi = std::max(d_hi, std::min(r, 6 * increment));
  if (!(d_hi > 0)) d_hi = 1;
  double e_lo, e_hi;
  Limits(young, &e_lo, &e_hi, 0.08);
  // Upper panel: e_p - e_min with the threshold, the 95 % band and the solved nodes.
  plvpor(0.13, 0.97, 0.42, 0.92);
  plwind(nu0, nu1, 0, 1.05 * d_hi);
  {
    const double band_x[4] = {profile.low, profile.high, profile.high, profile.low};
    const double band_y[4] = {0, 0, 1.05 * d_hi, 1.05 * d_hi};
    plcol0(8);
    plfill(4, band_x, band_y);
  }
  plcol0(1);
  plbox("bcst", 0, 0, "bcnstv", 0, 0);
  plmtex("l", 7.0, 0.5, 0.5, "e_p(nu) - e_min (m^2)");
  char title[160];
  std::snprintf(title, sizeof title,
                "Profile of the error along nu (least over E): 95 %% interval %.3f .. %.3f%s",
                profile.low, profile.high,
                profile.low_open || profile.high_open ? " (open at a bound)" : "");
  plmtex("t", 2.6, 0.5, 0.5, title);
  std::vector<double> clipped = rise;
  for (double& r : clipped) r = std::min(r, 1.05 * d_hi);
  Line(nu, clipped, 2, 1, 2.5);
  plcol0(2);
  plpoin(static_cast<PLINT>(nu.size()), nu.data(), clipped.data(), 17);
  Line({nu0, nu1}, {increment, increment}, 3, 2, 1.5);
  std::vector<double> node_x, node_y;
  for (double n : profile.nodes)
    if (n >= nu0 && n <= nu1) node_x.push_back(n), node_y.push_back(0.03 * d_hi);
  plcol0(3);
  if (!node_x.empty()) plpoin(static_cast<PLINT>(node_x.size()), node_x.data(), node_y.data(), 7);
  LegendEntry(0.03, 0.92, 2, 1, "profile");
  LegendEntry(0.03, 0.84, 3, 2, "95 % threshold");
  plcol0(1);
  plmtex("t", -6.8, 0.03, 0.0, "triangles: the nu solved (nodes)");
  // Lower panel: the E along the valley.
  plvpor(0.13, 0.97, 0.1, 0.36);
  plwind(nu0, nu1, e_lo, e_hi);
  {
    const double band_x[4] = {profile.low, profile.high, profile.high, profile.low};
    const double band_y[4] = {e_lo, e_lo, e_hi, e_hi};
    plcol0(8);
    plfill(4, band_x, band_y);
  }
  plcol0(1);
  plbox("bcnst", 0, 0, "bcnstv", 0, 0);
  plmtex("l", 7.0, 0.5, 0.5, "E along the valley (Pa)");
  plmtex("b", 2.8, 0.5, 0.5, "Poisson's ratio nu");
  Line(nu, young, 2, 1, 2.5);
  plcol0(2);
  plpoin(static_cast<PLINT>(nu.size()), nu.data(), young.data(), 17);
  canvas.Write(png);
}

}  // namespace pliant::calibration
