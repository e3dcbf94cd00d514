// Image regression: compare a rendered image with a reference, tolerant to small differences
// between Mesa versions and CPUs (llvmpipe's rasterisation can differ by a few levels on edges).
//
// Two images "match" when they have the same size and channel count and at most
// `max_differing_fraction` of their pixels differ, where a pixel differs when any channel's
// absolute difference exceeds `per_pixel_threshold` (0..255).
//
// Refreshing references on purpose: run the tests with PLIANT_UPDATE_REFERENCES=1 in the
// environment; CheckAgainstReference then (over)writes the reference with the actual image and
// passes. Review the new PNGs before committing them.
#pragma once

#include <cstdint>
#include <string>

#include "pliant/render/image.h"

namespace pliant::render {

struct CompareOptions {
  int per_pixel_threshold = 16;           ///< max |a - b| per channel that still counts as equal
  double max_differing_fraction = 0.005;  ///< allowed fraction of differing pixels, in [0, 1]
};

struct ImageComparison {
  bool same_shape = false;  ///< width, height and channels equal
  std::int64_t differing_pixels = 0;
  double differing_fraction = 0;  ///< differing_pixels / (width * height); 1 if shapes differ
  int max_difference = 0;         ///< largest per-channel |a - b| over the image
  bool passed = false;
  /// Visual diff (RGB, size of `expected`): the expected image dimmed to grey, with differing
  /// pixels in red (brighter = larger difference). Empty when shapes differ.
  Image8 diff;
  /// One line for a test log: sizes, counts, the thresholds and any files written.
  std::string summary;
};

/// Compares `actual` with `expected`. Never throws for differing shapes (it reports them).
ImageComparison CompareImages(const Image8& actual, const Image8& expected,
                              const CompareOptions& options = {});

/// True when the environment variable PLIANT_UPDATE_REFERENCES is set to "1".
bool UpdateReferencesRequested();

/// Compares `actual` with the PNG at `reference_path`. On failure writes
/// `<failure_dir>/<reference stem>.actual.png` and `.diff.png` and names them in `summary`.
/// With PLIANT_UPDATE_REFERENCES=1, writes `actual` to `reference_path` instead and passes.
/// A missing reference fails with a summary that says how to create it.
ImageComparison CheckAgainstReference(const Image8& actual, const std::string& reference_path,
                                      const std::string& failure_dir,
                                      const CompareOptions& options = {});

}  // namespace pliant::render
