#include "pliant/render/image_io.h"

#include <png.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#include "pliant/core/atomic_file.h"

namespace pliant::render {
namespace {

core::SourceLocation At(const std::string& path) { return core::SourceLocation{path, 0}; }

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// libpng reports errors by longjmp. The functions below that call setjmp keep only trivially
// destructible locals alive across the jump, collect libpng's message in `Error`, and the caller
// throws after they return.
struct PngError {
  char message[256] = {0};
};

void OnPngError(png_structp png, png_const_charp message) {
  auto* error = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(error->message, sizeof(error->message), "%s", message);
  png_longjmp(png, 1);
}
void OnPngWarning(png_structp, png_const_charp) {}

// Writes rows of `bit_depth` (8 or 16, 16-bit samples big-endian as PNG stores them).
bool WriteRows(std::FILE* file, int width, int height, int color_type, int bit_depth,
               png_bytep* rows, PngError* error) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, error, OnPngError, OnPngWarning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

File OpenOrThrow(const std::string& path, const char* mode, const char* what) {
  File file(std::fopen(path.c_str(), mode));
  PLIANT_CHECK_INPUT(file != nullptr, At(path), "cannot open ", what, " for ",
                     mode[0] == 'r' ? "reading" : "writing", ": ", std::strerror(errno));
  return file;
}

// Writes the rows through libpng to a temporary file that replaces `path` once complete.
void WritePngAtomically(const std::string& path, const char* what, int width, int height,
                        int color_type, int bit_depth, png_bytep* rows) {
  core::AtomicOutputFile out(path);
  File file(std::fopen(out.temp_path().c_str(), "wb"));
  PLIANT_CHECK_INPUT(file != nullptr, At(path), "cannot open ", what, " for writing: ",
                     std::strerror(errno));
  PngError error;
  const bool ok = WriteRows(file.get(), width, height, color_type, bit_depth, rows, &error);
  PLIANT_CHECK_INPUT(ok, At(path), "cannot write ", what, ": ", error.message);
  PLIANT_CHECK_INPUT(std::fclose(file.release()) == 0, At(path), "cannot write ", what, ": ",
                     std::strerror(errno));
  out.Commit();
}

struct PngHeader {
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0, channels = 0;
};

// Reads a PNG into `buffer` (allocated with std::malloc by this function; the caller frees).
// `transform` = 8: reduce to 8 bits and expand palettes; 16: require 16-bit grey.
bool ReadRows(std::FILE* file, int transform, PngHeader* header, unsigned char** buffer,
              PngError* error) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, error, OnPngError, OnPngWarning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  png_bytep* volatile rows = nullptr;  // volatile: modified between setjmp and longjmp
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::free(rows);
    std::free(*buffer);
    *buffer = nullptr;
    return false;
  }
  png_init_io(png, file);
  png_read_info(png, info);
  header->bit_depth = png_get_bit_depth(png, info);
  header->color_type = png_get_color_type(png, info);
  if (transform == 8) {
    if (header->color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (header->color_type == PNG_COLOR_TYPE_GRAY && header->bit_depth < 8) {
      png_set_expand_gray_1_2_4_to_8(png);
    }
    if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
    if (header->bit_depth == 16) png_set_strip_16(png);
  } else {
    if (header->bit_depth != 16 || header->color_type != PNG_COLOR_TYPE_GRAY) {
      std::snprintf(error->message, sizeof(error->message),
                    "expected a 16-bit grey PNG, got bit depth %d, colour type %d",
                    header->bit_depth, header->color_type);
      png_destroy_read_struct(&png, &info, nullptr);
      return false;
    }
    png_set_swap(png);  // PNG is big-endian; hand us host-order (little-endian) uint16
  }
  png_read_update_info(png, info);
  header->width = png_get_image_width(png, info);
  header->height = png_get_image_height(png, info);
  header->channels = png_get_channels(png, info);
  const png_size_t row_bytes = png_get_rowbytes(png, info);
  *buffer = static_cast<unsigned char*>(std::malloc(row_bytes * header->height));
  rows = static_cast<png_bytep*>(std::malloc(sizeof(png_bytep) * header->height));
  for (png_uint_32 j = 0; j < header->height; ++j) rows[j] = *buffer + j * row_bytes;
  png_read_image(png, rows);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  std::free(rows);
  return true;
}

}  // namespace

void WritePng(const std::string& path, const Image8& image) {
  PLIANT_CHECK_INPUT(
      image.width >= 1 && image.height >= 1 &&
          image.pixels.size() == std::size_t(image.width) * image.height * image.channels,
      At(path), "WritePng: image of ", image.width, "x", image.height, "x", image.channels, " has ",
      image.pixels.size(), " bytes");
  const int color_type = image.channels == 1   ? PNG_COLOR_TYPE_GRAY
                         : image.channels == 3 ? PNG_COLOR_TYPE_RGB
                         : image.channels == 4 ? PNG_COLOR_TYPE_RGBA
                                               : -1;
  PLIANT_CHECK_INPUT(color_type >= 0, At(path), "WritePng: channels = ", image.channels,
                     " must be 1, 3 or 4");
  std::vector<png_bytep> rows(image.height);
  for (int j = 0; j < image.height; ++j) {
    rows[j] = const_cast<png_bytep>(image.at(0, j));
  }
  WritePngAtomically(path, "PNG", image.width, image.height, color_type, 8, rows.data());
}

Image8 ReadPng(const std::string& path) {
  File file = OpenOrThrow(path, "rb", "PNG");
  PngHeader header;
  unsigned char* buffer = nullptr;
  PngError error;
  const bool ok = ReadRows(file.get(), 8, &header, &buffer, &error);
  PLIANT_CHECK_INPUT(ok, At(path), "cannot read PNG: ", error.message);
  std::unique_ptr<unsigned char, decltype(&std::free)> owned(buffer, &std::free);
  const int in_channels = header.channels;
  // Grey+alpha becomes RGBA so that the result is always 1, 3 or 4 channels.
  const int out_channels = in_channels == 2 ? 4 : in_channels;
  Image8 image{int(header.width), int(header.height), out_channels};
  const std::size_t n = std::size_t(header.width) * header.height;
  if (in_channels == 2) {
    for (std::size_t p = 0; p < n; ++p) {
      const unsigned char g = buffer[2 * p], a = buffer[2 * p + 1];
      image.pixels[4 * p + 0] = image.pixels[4 * p + 1] = image.pixels[4 * p + 2] = g;
      image.pixels[4 * p + 3] = a;
    }
  } else {
    std::memcpy(image.pixels.data(), buffer, n * in_channels);
  }
  return image;
}

void WriteDepthPngMillimetres(const std::string& path, const DepthImage& depth) {
  PLIANT_CHECK_INPUT(depth.width >= 1 && depth.height >= 1 &&
                         depth.metres.size() == std::size_t(depth.width) * depth.height,
                     At(path), "WriteDepthPngMillimetres: depth image of ", depth.width, "x",
                     depth.height, " has ", depth.metres.size(), " values");
  // PNG samples are big-endian.
  std::vector<unsigned char> bytes(depth.metres.size() * 2);
  for (std::size_t p = 0; p < depth.metres.size(); ++p) {
    const double mm = std::round(double(depth.metres[p]) * 1000.0);
    const unsigned value = (std::isfinite(mm) && mm >= 1.0 && mm <= 65535.0) ? unsigned(mm) : 0u;
    bytes[2 * p] = static_cast<unsigned char>(value >> 8);
    bytes[2 * p + 1] = static_cast<unsigned char>(value & 0xff);
  }
  std::vector<png_bytep> rows(depth.height);
  for (int j = 0; j < depth.height; ++j) rows[j] = bytes.data() + std::size_t(j) * depth.width * 2;
  WritePngAtomically(path, "depth PNG", depth.width, depth.height, PNG_COLOR_TYPE_GRAY, 16,
                     rows.data());
}

DepthImage ReadDepthPngMillimetres(const std::string& path) {
  File file = OpenOrThrow(path, "rb", "depth PNG");
  PngHeader header;
  unsigned char* buffer = nullptr;
  PngError error;
  const bool ok = ReadRows(file.get(), 16, &header, &buffer, &error);
  PLIANT_CHECK_INPUT(ok, At(path), "cannot read depth PNG: ", error.message);
  std::unique_ptr<unsigned char, decltype(&std::free)> owned(buffer, &std::free);
  DepthImage depth{int(header.width), int(header.height)};
  for (std::size_t p = 0; p < depth.metres.size(); ++p) {
    std::uint16_t mm;
    std::memcpy(&mm, buffer + 2 * p, 2);
    depth.metres[p] = float(mm) / 1000.0f;
  }
  return depth;
}

void WritePfm(const std::string& path, const DepthImage& depth) {
  PLIANT_CHECK_INPUT(depth.width >= 1 && depth.height >= 1 &&
                         depth.metres.size() == std::size_t(depth.width) * depth.height,
                     At(path), "WritePfm: depth image of ", depth.width, "x", depth.height, " has ",
                     depth.metres.size(), " values");
  static_assert(sizeof(float) == 4);
  core::AtomicOutputFile file(path);
  std::ostream& out = file.stream();
  out << "Pf\n" << depth.width << " " << depth.height << "\n-1.0\n";
  std::vector<unsigned char> row(std::size_t(depth.width) * 4);
  for (int j = depth.height - 1; j >= 0; --j) {  // PFM stores the bottom row first
    for (int i = 0; i < depth.width; ++i) {
      std::uint32_t bits;
      const float value = depth.at(i, j);
      std::memcpy(&bits, &value, 4);
      for (int b = 0; b < 4; ++b) row[4 * i + b] = static_cast<unsigned char>(bits >> (8 * b));
    }
    out.write(reinterpret_cast<const char*>(row.data()), std::streamsize(row.size()));
  }
  file.Commit();
}

DepthImage ReadPfm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  PLIANT_CHECK_INPUT(in.good(), At(path), "cannot open PFM for reading: ", std::strerror(errno));
  std::string magic;
  long long width = 0, height = 0;
  double scale = 0.0;
  in >> magic >> width >> height >> scale;
  PLIANT_CHECK_INPUT(in.good() && magic == "Pf", At(path),
                     "not a single-channel PFM (expected header \"Pf\", got \"", magic, "\")");
  PLIANT_CHECK_INPUT(width >= 1 && height >= 1 && width <= 65536 && height <= 65536, At(path),
                     "PFM size ", width, "x", height, " is out of range");
  PLIANT_CHECK_INPUT(scale != 0.0 && std::isfinite(scale), At(path), "PFM scale ", scale,
                     " must be nonzero");
  in.get();  // the single whitespace character that ends the header
  const bool little_endian = scale < 0.0;
  DepthImage depth{int(width), int(height)};
  std::vector<unsigned char> row(std::size_t(width) * 4);
  for (long long j = height - 1; j >= 0; --j) {
    in.read(reinterpret_cast<char*>(row.data()), std::streamsize(row.size()));
    PLIANT_CHECK_INPUT(in.gcount() == std::streamsize(row.size()), At(path),
                       "PFM is truncated: expected ", width * height * 4, " bytes of data");
    for (long long i = 0; i < width; ++i) {
      std::uint32_t bits = 0;
      for (int b = 0; b < 4; ++b) {
        const int shift = little_endian ? 8 * b : 8 * (3 - b);
        bits |= std::uint32_t(row[4 * i + b]) << shift;
      }
      float value;
      std::memcpy(&value, &bits, 4);
      depth.at(int(i), int(j)) = value;
    }
  }
  return depth;
}

}  // namespace pliant::render
