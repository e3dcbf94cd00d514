// The convergence plot (the paper's Fig. 3), drawn with OpenCV (the one translation unit of the
// module that includes OpenCV) and written through the render plugin's PNG writer.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pliant/calibration/calibrate.h"
#include "pliant/calibration/profile.h"
#include "pliant/render/image.h"
#include "pliant/render/image_io.h"

namespace pliant::calibration {

namespace {

void WritePlotPng(const cv::Mat& img, const std::filesystem::path& png) {
  render::Image8 out(img.cols, img.rows, 3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      std::uint8_t* q = out.at(x, y);
      q[0] = p[2];
      q[1] = p[1];
      q[2] = p[0];
    }
  render::WritePng(png.string(), out);
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

}  // namespace

void WriteConvergencePlot(const std::vector<SimplexTraceRow>& trace, int starts,
                          const std::filesystem::path& png) {
  const int w = 900, h = 560, left = 90, right = 20, top = 40, bottom = 60;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  int max_it = 1;
  for (const auto& r : trace) {
    if (r.best > 0 && r.best < 1e299) lo = std::min(lo, r.best);
    if (r.worst > 0 && r.worst < 1e299) hi = std::max(hi, r.worst);
    max_it = std::max(max_it, r.iteration);
  }
  if (!(lo < hi)) lo = 1e-9, hi = 1e-3;
  const double l0 = std::floor(std::log10(lo)), l1 = std::ceil(std::log10(hi));
  const double span = std::max(l1 - l0, 1.0);
  auto px = [&](double it) { return left + (w - left - right) * it / max_it; };
  auto py = [&](double v) {
    const double l = std::log10(std::clamp(v, std::pow(10.0, l0), std::pow(10.0, l0 + span)));
    return top + (h - top - bottom) * (1.0 - (l - l0) / span);
  };
  const cv::Scalar black(0, 0, 0), grey(210, 210, 210);
  for (int d = 0; d <= static_cast<int>(span); ++d) {
    const int y = static_cast<int>(py(std::pow(10.0, l0 + d)));
    cv::line(img, {left, y}, {w - right, y}, grey, 1);
    char label[32];
    std::snprintf(label, sizeof label, "1e%d", static_cast<int>(l0) + d);
    cv::putText(img, label, {10, y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  }
  for (int k = 0; k <= 5; ++k) {
    const int it = max_it * k / 5;
    const int x = static_cast<int>(px(it));
    cv::line(img, {x, h - bottom}, {x, h - bottom + 5}, black, 1);
    cv::putText(img, std::to_string(it), {x - 10, h - bottom + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {left, top}, {w - right, h - bottom}, black, 1);
  cv::putText(img, "iteration (objective calls of the start)", {left + 200, h - 15},
              cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  cv::putText(img, "e (m^2): best / intermediate / worst of the simplex, per start",
              {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  // BGR: best blue, intermediate green, worst red; starts dashed differently by thickness.
  const cv::Scalar colour[3] = {cv::Scalar(200, 60, 0), cv::Scalar(40, 160, 40),
                                cv::Scalar(30, 30, 220)};
  for (int s = 0; s < starts; ++s) {
    std::vector<const SimplexTraceRow*> rows;
    for (const auto& r : trace)
      if (r.start == s) rows.push_back(&r);
    for (std::size_t k = 1; k < rows.size(); ++k) {
      const double v0[3] = {rows[k - 1]->best, rows[k - 1]->intermediate, rows[k - 1]->worst};
      const double v1[3] = {rows[k]->best, rows[k]->intermediate, rows[k]->worst};
      for (int c = 0; c < 3; ++c) {
        cv::line(img, {static_cast<int>(px(rows[k - 1]->iteration)), static_cast<int>(py(v0[c]))},
                 {static_cast<int>(px(rows[k]->iteration)), static_cast<int>(py(v1[c]))},
                 colour[c], 1 + (s % 3 == 0), cv::LINE_AA);
      }
    }
  }
  const char* names[3] = {"best", "intermediate", "worst"};
  for (int c = 0; c < 3; ++c) {
    cv::line(img, {w - 200, top + 20 + 20 * c}, {w - 170, top + 20 + 20 * c}, colour[c], 2);
    cv::putText(img, names[c], {w - 160, top + 25 + 20 * c}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black,
                1, cv::LINE_AA);
  }
  WritePlotPng(img, png);
}

void WriteProfilePlot(const NuProfile& profile, const std::filesystem::path& png) {
  // Upper panel: e_p(nu) - e*; lower panel: the E along the valley; the 95 % interval shaded.
  const int w = 900, h = 700, left = 100, right = 30, top = 40, split = 430, bottom = 60;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar black(0, 0, 0), grey(210, 210, 210), blue(200, 60, 0), red(30, 30, 220),
      band(235, 225, 205);
  const auto& pts = profile.points;
  if (pts.empty()) {
    Text(img, "no profile", {left, top + 40});
    WritePlotPng(img, png);
    return;
  }
  double nu0 = pts.front().nu, nu1 = pts.back().nu;
  if (!(nu1 > nu0)) nu0 -= 0.01, nu1 += 0.01;
  const double increment = profile.threshold - profile.optimum_error;
  double d_hi = 2 * increment, e_lo = HUGE_VAL, e_hi = -HUGE_VAL;
  for (const auto& p : pts) {
    d_hi = std::max(d_hi, std::min(p.error - profile.optimum_error, 6 * increment));
    e_lo = std::min(e_lo, p.young);
    e_hi = std::max(e_hi, p.young);
  }
  if (!(d_hi > 0)) d_hi = 1e-12;
  if (!(e_hi > e_lo)) e_lo *= 0.99, e_hi *= 1.01;
  const double e_pad = 0.08 * (e_hi - e_lo);
  e_lo -= e_pad;
  e_hi += e_pad;
  const int upper_bottom = split - 30;
  auto px = [&](double nu) {
    return static_cast<int>(left + (w - left - right) * (nu - nu0) / (nu1 - nu0));
  };
  auto py_top = [&](double d) {
    return static_cast<int>(top + (upper_bottom - top) * (1.0 - std::clamp(d / d_hi, 0.0, 1.0)));
  };
  auto py_low = [&](double e) {
    return static_cast<int>(split + (h - bottom - split) * (1.0 - (e - e_lo) / (e_hi - e_lo)));
  };
  cv::rectangle(img, {px(profile.low), top}, {px(profile.high), h - bottom}, band, cv::FILLED);
  char label[128];
  for (int k = 0; k <= 4; ++k) {
    const int y = py_top(d_hi * k / 4);
    cv::line(img, {left, y}, {w - right, y}, grey, 1);
    std::snprintf(label, sizeof label, "%.2g", d_hi * k / 4);
    Text(img, label, {10, y + 5});
    const double e = e_lo + (e_hi - e_lo) * k / 4;
    const int y2 = py_low(e);
    cv::line(img, {left, y2}, {w - right, y2}, grey, 1);
    std::snprintf(label, sizeof label, "%.4g", e);
    Text(img, label, {10, y2 + 5});
  }
  cv::rectangle(img, {left, top}, {w - right, upper_bottom}, black, 1);
  cv::rectangle(img, {left, split}, {w - right, h - bottom}, black, 1);
  const double span = nu1 - nu0;
  const double tick = span > 0.2 ? 0.05 : span > 0.08 ? 0.02 : 0.01;
  for (double t = std::ceil(nu0 / tick - 1e-9) * tick; t <= nu1 + 1e-9; t += tick) {
    const int x = px(t);
    cv::line(img, {x, h - bottom}, {x, h - bottom + 5}, black, 1);
    std::snprintf(label, sizeof label, "%.2f", t);
    Text(img, label, {x - 16, h - bottom + 22});
  }
  const int yt = py_top(increment);
  cv::line(img, {left, yt}, {w - right, yt}, red, 1, cv::LINE_AA);
  Text(img, "95 % threshold", {w - right - 140, yt - 6});
  for (std::size_t k = 1; k < pts.size(); ++k) {
    cv::line(img, {px(pts[k - 1].nu), py_top(pts[k - 1].error - profile.optimum_error)},
             {px(pts[k].nu), py_top(pts[k].error - profile.optimum_error)}, blue, 2, cv::LINE_AA);
    cv::line(img, {px(pts[k - 1].nu), py_low(pts[k - 1].young)},
             {px(pts[k].nu), py_low(pts[k].young)}, blue, 2, cv::LINE_AA);
  }
  for (const auto& p : pts) {
    cv::circle(img, {px(p.nu), py_top(p.error - profile.optimum_error)}, 3, blue, cv::FILLED);
    cv::circle(img, {px(p.nu), py_low(p.young)}, 3, blue, cv::FILLED);
  }
  for (double n : profile.nodes)
    if (n >= nu0 - 1e-9 && n <= nu1 + 1e-9) cv::drawMarker(img, {px(n), upper_bottom}, red, cv::MARKER_TRIANGLE_UP, 12, 2);
  std::snprintf(label, sizeof label,
                "e_p(nu) - e* (m^2), the least error over E; 95 %% interval [%.3f, %.3f]%s",
                profile.low, profile.high,
                profile.low_open || profile.high_open ? ", open at a bound" : "");
  Text(img, label, {left - 60, 25});
  Text(img, "triangles: the nu solved", {left + 8, upper_bottom - 10}, 0.45);
  Text(img, "E along the valley (Pa)", {left + 8, split + 20});
  Text(img, "Poisson's ratio nu", {left + 300, h - 15}, 0.55);
  WritePlotPng(img, png);
}

}  // namespace pliant::calibration
