#include "pliant/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "pliant/core/error.h"

namespace pliant::core {

namespace fs = std::filesystem;

namespace {

std::atomic<unsigned> temp_counter{0};

// Creates a new file (O_EXCL) beside `path`, with the permissions a plain open would give (0666
// less the umask), and returns its name.
std::string CreateTempBeside(const std::string& path) {
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  for (int attempt = 0;; ++attempt) {
    const std::string name = "." + target.filename().string() + ".tmp-" +
                             std::to_string(::getpid()) + "-" + std::to_string(temp_counter++);
    const std::string temp = (dir / name).string();
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      return temp;
    }
    PLIANT_CHECK_INPUT(errno == EEXIST && attempt < 100, SourceLocation{path},
                       "cannot create a file in '", dir.string(), "': ", std::strerror(errno));
  }
}

}  // namespace

AtomicOutputFile::AtomicOutputFile(std::string path, bool binary)
    : path_(std::move(path)), temp_path_(CreateTempBeside(path_)) {
  stream_.open(temp_path_, binary ? std::ios::out | std::ios::trunc | std::ios::binary
                                  : std::ios::out | std::ios::trunc);
  if (!stream_.good()) {
    std::remove(temp_path_.c_str());
    throw InputError({path_}, StrCat("cannot write '", temp_path_, "'"));
  }
}

AtomicOutputFile::~AtomicOutputFile() {
  if (committed_) return;
  stream_.close();
  std::remove(temp_path_.c_str());
}

void AtomicOutputFile::Commit() {
  PLIANT_ASSERT(!committed_, "AtomicOutputFile::Commit called twice for ", path_);
  stream_.close();
  auto fail = [&](const std::string& what) {
    std::remove(temp_path_.c_str());
    committed_ = true;  // nothing left to clean up
    throw InputError({path_}, what);
  };
  if (stream_.fail()) fail("error while writing the file (disk full?); the old file is kept");
  // Flush the data to disk before the rename, so that a crash after it cannot leave an empty
  // file under the new name.
  const int fd = ::open(temp_path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || ::fsync(fd) != 0) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    fail(StrCat("cannot flush the file to disk: ", why, "; the old file is kept"));
  }
  ::close(fd);
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0)
    fail(StrCat("cannot replace the file: ", std::strerror(errno), "; the old file is kept"));
  committed_ = true;
}

void WriteFileAtomically(const std::string& path, std::string_view bytes) {
  AtomicOutputFile out(path);
  out.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.Commit();
}

}  // namespace pliant::core
