// Output files written atomically: the bytes go to a temporary file in the same folder, which
// replaces the target by rename(2) only once it is complete and flushed to disk. A reader, or a
// run interrupted at any point, sees the old file or the new one, never a truncated one.
//
//   AtomicOutputFile out("result.json");
//   out.stream() << json;
//   out.Commit();  // without Commit (an exception, a return), the target is left as it was
//
// Writers that need a file name of their own (libpng, fopen) write to temp_path(), then Commit().
// A process killed before Commit leaves the old file and a hidden `.<name>.tmp-<pid>-<n>`.
#pragma once

#include <fstream>
#include <string>
#include <string_view>

namespace pliant::core {

class AtomicOutputFile {
 public:
  /// Creates the temporary file `.<name>.tmp-<pid>-<n>` beside `path`. Throws InputError at
  /// `path` if it cannot (missing folder, no permission). The folder is not created.
  explicit AtomicOutputFile(std::string path, bool binary = true);
  /// Removes the temporary file unless Commit() succeeded; the target is untouched.
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  /// The stream writing the temporary file.
  std::ostream& stream() { return stream_; }
  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_path_; }

  /// Closes the stream, checks that every write succeeded, flushes the file to disk and renames
  /// it over `path`. Throws InputError at `path` (and removes the temporary file) on failure.
  void Commit();

 private:
  std::string path_;
  std::string temp_path_;
  std::ofstream stream_;
  bool committed_ = false;
};

/// Writes `bytes` to `path` atomically (an AtomicOutputFile, committed).
void WriteFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace pliant::core
