// Image files: PNG through libpng, and float depth as PFM.
//
// Formats:
// - Colour: 8-bit PNG, grey / RGB / RGBA (Image8::channels 1 / 3 / 4).
// - Depth, 16-bit PNG: one grey 16-bit channel, value = depth in millimetres rounded to the
//   nearest integer; 0 means "no depth" (background, or depth outside [0.5 mm, 65.535 m]).
//   This is the convention of Kinect-style RGB-D datasets (TUM uses a factor 5000; we use 1000).
// - Depth, float: PFM ("portable float map"), readable by OpenCV's cv::imread and a few lines of
//   numpy. Header of three ASCII lines: "Pf", "<width> <height>", "-1.0" (negative scale =
//   little-endian), each ended by a single '\n'; then width * height little-endian IEEE float32
//   values, row by row **from the bottom row of the image to the top row** (the PFM rule), each
//   row left to right. Values are metres (camera z), 0 = no depth. Lossless.
//
// Every reader and writer throws core::InputError naming the file on failure.
#pragma once

#include <string>

#include "pliant/render/image.h"

namespace pliant::render {

void WritePng(const std::string& path, const Image8& image);
/// Reads an 8- or 16-bit PNG (grey, grey+alpha, RGB, RGBA, palette) as 8-bit: palette is
/// expanded to RGB, grey+alpha to RGBA, 16-bit samples keep their high byte.
Image8 ReadPng(const std::string& path);

/// 16-bit millimetre depth PNG (see above).
void WriteDepthPngMillimetres(const std::string& path, const DepthImage& depth);
/// Reads a 16-bit grey PNG of millimetres into metres (0 stays 0).
DepthImage ReadDepthPngMillimetres(const std::string& path);

/// Float depth file (PFM, see above).
void WritePfm(const std::string& path, const DepthImage& depth);
DepthImage ReadPfm(const std::string& path);

}  // namespace pliant::render
