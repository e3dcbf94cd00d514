// The convergence plot (the paper's Fig. 3), drawn with OpenCV (the one translation unit of the
// module that includes OpenCV) and written through the render plugin's PNG writer.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pliant/calibration/calibrate.h"
#include "pliant/render/image.h"
#include "pliant/render/image_io.h"

namespace pliant::calibration {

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
  render::Image8 out(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      std::uint8_t* q = out.at(x, y);
      q[0] = p[2];
      q[1] = p[1];
      q[2] = p[0];
    }
  render::WritePng(png.string(), out);
}

}  // namespace pliant::calibration
