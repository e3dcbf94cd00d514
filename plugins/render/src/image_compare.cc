#include "pliant/render/image_compare.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "pliant/render/image_io.h"

namespace pliant::render {

ImageComparison CompareImages(const Image8& actual, const Image8& expected,
                              const CompareOptions& options) {
  PLIANT_CHECK_INPUT(
      options.per_pixel_threshold >= 0 && options.max_differing_fraction >= 0.0 &&
          options.max_differing_fraction <= 1.0,
      core::SourceLocation{}, "CompareImages: per_pixel_threshold = ", options.per_pixel_threshold,
      " must be >= 0 and max_differing_fraction = ", options.max_differing_fraction, " in [0, 1]");
  ImageComparison result;
  std::ostringstream summary;
  result.same_shape = actual.width == expected.width && actual.height == expected.height &&
                      actual.channels == expected.channels && expected.width > 0 &&
                      actual.pixels.size() == expected.pixels.size();
  if (!result.same_shape) {
    result.differing_fraction = 1.0;
    summary << "image shapes differ: actual " << actual.width << "x" << actual.height << "x"
            << actual.channels << ", expected " << expected.width << "x" << expected.height << "x"
            << expected.channels;
    result.summary = summary.str();
    return result;
  }
  const int c = expected.channels;
  result.diff = Image8(expected.width, expected.height, 3);
  const std::size_t n = std::size_t(expected.width) * expected.height;
  for (std::size_t p = 0; p < n; ++p) {
    int largest = 0, grey = 0;
    for (int k = 0; k < c; ++k) {
      const int a = actual.pixels[p * c + k], b = expected.pixels[p * c + k];
      largest = std::max(largest, std::abs(a - b));
      if (k < 3) grey += b;
    }
    grey /= std::min(c, 3);
    result.max_difference = std::max(result.max_difference, largest);
    std::uint8_t* d = &result.diff.pixels[p * 3];
    if (largest > options.per_pixel_threshold) {
      ++result.differing_pixels;
      d[0] = std::uint8_t(std::min(255, 128 + largest));
      d[1] = d[2] = 0;
    } else {
      d[0] = d[1] = d[2] = std::uint8_t(64 + grey / 4);
    }
  }
  result.differing_fraction = double(result.differing_pixels) / double(n);
  result.passed = result.differing_fraction <= options.max_differing_fraction;
  summary << result.differing_pixels << " of " << n << " pixels ("
          << 100.0 * result.differing_fraction << "%) differ by more than "
          << options.per_pixel_threshold << " (allowed " << 100.0 * options.max_differing_fraction
          << "%), max difference " << result.max_difference;
  result.summary = summary.str();
  return result;
}

bool UpdateReferencesRequested() {
  const char* value = std::getenv("PLIANT_UPDATE_REFERENCES");
  return value != nullptr && std::string(value) == "1";
}

ImageComparison CheckAgainstReference(const Image8& actual, const std::string& reference_path,
                                      const std::string& failure_dir,
                                      const CompareOptions& options) {
  namespace fs = std::filesystem;
  if (UpdateReferencesRequested()) {
    if (fs::path(reference_path).has_parent_path()) {
      fs::create_directories(fs::path(reference_path).parent_path());
    }
    WritePng(reference_path, actual);
    ImageComparison result;
    result.same_shape = true;
    result.passed = true;
    result.summary = "PLIANT_UPDATE_REFERENCES=1: wrote reference " + reference_path;
    return result;
  }
  if (!fs::exists(reference_path)) {
    ImageComparison result;
    result.summary = "reference " + reference_path +
                     " does not exist; run the test with PLIANT_UPDATE_REFERENCES=1 to create it";
    return result;
  }
  ImageComparison result = CompareImages(actual, ReadPng(reference_path), options);
  if (!result.passed) {
    fs::create_directories(failure_dir);
    const std::string stem = fs::path(reference_path).stem().string();
    const std::string actual_path = (fs::path(failure_dir) / (stem + ".actual.png")).string();
    WritePng(actual_path, actual);
    result.summary += "; wrote " + actual_path;
    if (result.same_shape) {
      const std::string diff_path = (fs::path(failure_dir) / (stem + ".diff.png")).string();
      WritePng(diff_path, result.diff);
      result.summary += " and " + diff_path;
    }
    result.summary += " (reference " + reference_path +
                      "; if the change is intended, rerun with PLIANT_UPDATE_REFERENCES=1)";
  }
  return result;
}

}  // namespace pliant::render
