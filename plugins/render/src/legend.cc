#include "pliant/render/legend.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>

namespace pliant::render {
namespace {

// 5x7 glyphs, one string of 7 rows per character ('#' = ink).
struct Glyph {
  char c;
  const char* rows[7];
};
constexpr Glyph kFont[] = {
    {'0', {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
    {'1', {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'2', {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
    {'3', {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
    {'4', {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
    {'5', {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
    {'6', {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
    {'7', {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
    {'8', {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
    {'9', {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
    {'.', {".....", ".....", ".....", ".....", ".....", ".##..", ".##.."}},
    {'-', {".....", ".....", ".....", ".###.", ".....", ".....", "....."}},
    {'+', {".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."}},
    {'e', {".....", ".....", ".###.", "#...#", "#####", "#....", ".###."}},
    {' ', {".....", ".....", ".....", ".....", ".....", ".....", "....."}},
};

const Glyph* FindGlyph(char c) {
  for (const Glyph& g : kFont) {
    if (g.c == c) return &g;
  }
  return nullptr;
}

void SetPixel(Image8& image, int i, int j, const std::uint8_t rgb[3]) {
  if (i < 0 || j < 0 || i >= image.width || j >= image.height) return;
  std::uint8_t* p = image.at(i, j);
  p[0] = rgb[0];
  p[1] = rgb[1];
  p[2] = rgb[2];
  if (image.channels == 4) p[3] = 255;
}

int TextWidth(const std::string& text, int scale) { return int(text.size()) * 6 * scale - scale; }

// Draws `text` with its top-left corner at (x, y).
void DrawText(Image8& image, const std::string& text, int x, int y, int scale,
              const std::uint8_t rgb[3]) {
  for (char c : text) {
    if (const Glyph* g = FindGlyph(c)) {
      for (int r = 0; r < 7; ++r) {
        for (int col = 0; col < 5; ++col) {
          if (g->rows[r][col] != '#') continue;
          for (int dy = 0; dy < scale; ++dy) {
            for (int dx = 0; dx < scale; ++dx) {
              SetPixel(image, x + col * scale + dx, y + r * scale + dy, rgb);
            }
          }
        }
      }
    }
    x += 6 * scale;
  }
}

std::string Label(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g", value);
  return buffer;
}

}  // namespace

void DrawLegend(Image8& image, ColorMap map, double min, double max, const LegendOptions& options) {
  PLIANT_CHECK_INPUT(image.channels == 3 || image.channels == 4, core::SourceLocation{},
                     "DrawLegend: image must have 3 or 4 channels, got ", image.channels);
  const int scale = std::max(1, image.height / 240);
  const int bar_h = std::max(8, int(options.bar_height_fraction * image.height));
  const int bar_w = std::max(6, int(options.bar_width_fraction * image.width));
  const std::string labels[3] = {Label(max), Label(0.5 * (min + max)), Label(min)};
  int label_w = 0;
  for (const auto& l : labels) label_w = std::max(label_w, TextWidth(l, scale));
  const int x1 = image.width - options.margin_px;  // bar's right edge (exclusive)
  const int x0 = x1 - bar_w;
  const int y0 = (image.height - bar_h) / 2;
  const int y1 = y0 + bar_h;
  const std::uint8_t black[3] = {0, 0, 0};
  // Contrast: labels sit left of the bar on whatever was rendered there.
  const std::uint8_t* probe = image.at(std::clamp(x0 - label_w / 2, 0, image.width - 1), y0);
  const int luminance = (299 * probe[0] + 587 * probe[1] + 114 * probe[2]) / 1000;
  const std::uint8_t white[3] = {255, 255, 255};
  const std::uint8_t* ink = luminance > 128 ? black : white;
  for (int j = y0; j < y1; ++j) {
    const double t = 1.0 - double(j - y0) / std::max(1, bar_h - 1);
    const Color c = EvaluateColorMap(map, t);
    const std::uint8_t rgb[3] = {std::uint8_t(std::lround(255 * c[0])),
                                 std::uint8_t(std::lround(255 * c[1])),
                                 std::uint8_t(std::lround(255 * c[2]))};
    for (int i = x0; i < x1; ++i) SetPixel(image, i, j, rgb);
  }
  for (int i = x0 - 1; i <= x1; ++i) {  // frame
    SetPixel(image, i, y0 - 1, ink);
    SetPixel(image, i, y1, ink);
  }
  for (int j = y0 - 1; j <= y1; ++j) {
    SetPixel(image, x0 - 1, j, ink);
    SetPixel(image, x1, j, ink);
  }
  const int text_h = 7 * scale;
  const int ys[3] = {y0, (y0 + y1) / 2 - text_h / 2, y1 - text_h};
  for (int k = 0; k < 3; ++k) {
    const int x = x0 - 2 * scale - 2 - TextWidth(labels[k], scale);
    DrawText(image, labels[k], x, ys[k], scale, ink);
  }
}

}  // namespace pliant::render
