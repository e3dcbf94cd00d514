// Atomic output files: the target holds the old content or the new one, never part of it, and
// no temporary file is left behind.
#include "pliant/core/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pliant/core/error.h"

namespace pliant::core {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("pliant_atomic_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Read(const std::string& name) const {
    std::ifstream in(dir_ / name, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  // Every file in the folder, to see that no temporary file is left.
  std::vector<std::string> Files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(AtomicFileTest, CommitReplacesTheFile) {
  WriteFileAtomically(Path("result.json"), "old\n");
  AtomicOutputFile out(Path("result.json"));
  out.stream() << "new, ";
  // Until Commit the target keeps its old content, and the bytes are in a file beside it.
  EXPECT_EQ(Read("result.json"), "old\n");
  EXPECT_EQ(fs::path(out.temp_path()).parent_path(), dir_);
  out.stream() << "complete\n";
  out.Commit();
  EXPECT_EQ(Read("result.json"), "new, complete\n");
  EXPECT_EQ(Files(), std::vector<std::string>{"result.json"});
}

TEST_F(AtomicFileTest, AFailureBeforeCommitKeepsTheOldFileAndLeavesNoTemporary) {
  WriteFileAtomically(Path("result.json"), "{\"complete\": true}\n");
  try {
    AtomicOutputFile out(Path("result.json"));
    out.stream() << "{\"half\": ";
    throw std::runtime_error("interrupted");  // e.g. an exception while computing the rest
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(Read("result.json"), "{\"complete\": true}\n");
  EXPECT_EQ(Files(), std::vector<std::string>{"result.json"});
  // With no old file, nothing appears.
  {
    AtomicOutputFile out(Path("trace.csv"));
    out.stream() << "start,iteration\n";
  }
  EXPECT_EQ(Files(), std::vector<std::string>{"result.json"});
}

TEST_F(AtomicFileTest, AProcessKilledWhileWritingLeavesTheOldFile) {
  WriteFileAtomically(Path("result.json"), "old\n");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    AtomicOutputFile out(Path("result.json"));
    out.stream() << "half of a new res" << std::flush;
    ::_exit(0);  // as if killed: no destructor, no Commit
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_EQ(Read("result.json"), "old\n");
  // What a kill leaves is a hidden temporary file that names its target and process.
  const std::vector<std::string> files = Files();
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0].rfind(".result.json.tmp-" + std::to_string(child) + "-", 0), 0u) << files[0];
}

TEST_F(AtomicFileTest, AFailedCommitKeepsTheOldFile) {
  // The target is a non-empty folder: the rename fails, the folder and its file stay.
  fs::create_directories(dir_ / "out.json");
  std::ofstream(dir_ / "out.json" / "inside") << "x";
  AtomicOutputFile out(Path("out.json"));
  out.stream() << "bytes";
  try {
    out.Commit();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(Path("out.json") + ": error: cannot replace the file: ",
                                          0),
              0u)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("; the old file is kept"), std::string::npos);
  }
  EXPECT_EQ(Files(), std::vector<std::string>{"out.json"});
  EXPECT_TRUE(fs::is_directory(dir_ / "out.json"));
}

TEST_F(AtomicFileTest, AMissingFolderIsAnInputError) {
  try {
    WriteFileAtomically(Path("no/such/dir/result.json"), "x");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), Path("no/such/dir/result.json") +
                                         ": error: cannot create a file in '" +
                                         Path("no/such/dir") + "': No such file or directory");
  }
}

TEST_F(AtomicFileTest, TheFileGetsTheUsualPermissions) {
  const mode_t mask = ::umask(022);
  WriteFileAtomically(Path("a.csv"), "x");
  ::umask(mask);
  EXPECT_EQ(fs::status(dir_ / "a.csv").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                fs::perms::others_read);
}

TEST_F(AtomicFileTest, BinaryBytesArriveUnchanged) {
  const std::string bytes("a\0b\r\n\xff", 6);
  WriteFileAtomically(Path("x.bin"), bytes);
  EXPECT_EQ(Read("x.bin"), bytes);
}

}  // namespace
}  // namespace pliant::core
