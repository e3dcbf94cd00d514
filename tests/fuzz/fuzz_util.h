// Helpers shared by the fuzz targets (header only: each target is its own executable).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace pliant::fuzz {

/// A scratch folder in the temp directory, made once per process: `pliant_fuzz_<name>`.
inline std::filesystem::path ScratchDir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("pliant_fuzz_" + name);
  std::filesystem::create_directories(d);
  return d;
}

inline void WriteBytes(const std::filesystem::path& file, std::string_view bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string_view AsText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace pliant::fuzz
