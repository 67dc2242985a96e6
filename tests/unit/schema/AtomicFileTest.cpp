// AtomicFile: whole or nothing, never through a planted link, errors that name the file.
#include "granular/schema/AtomicFile.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fs = std::filesystem;
using granular::schema::AtomicFile;
using granular::schema::FileWriteError;
using granular::schema::writeFileAtomically;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "granular-atomic-XXXXXX").string();
    path = ::mkdtemp(pattern.data());
  }
  ~TempDir() { fs::remove_all(path); }
};

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::size_t entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), {}));
}

}  // namespace

TEST(AtomicFile, WritesTheWholeFileAndLeavesNoTemporary) {
  TempDir dir;
  writeFileAtomically(dir.path / "a.json", "{\"x\":1}\n");
  EXPECT_EQ(read(dir.path / "a.json"), "{\"x\":1}\n");
  writeFileAtomically(dir.path / "a.json", "second");
  EXPECT_EQ(read(dir.path / "a.json"), "second");
  EXPECT_EQ(entries(dir.path), 1u);
}

TEST(AtomicFile, ReplacesAPlantedLinkInsteadOfWritingThroughIt) {
  TempDir dir;
  const fs::path victim = dir.path / "victim";
  { std::ofstream(victim) << "precious"; }
  fs::create_symlink(victim, dir.path / "plot.svg");
  writeFileAtomically(dir.path / "plot.svg", "<svg/>");
  EXPECT_EQ(read(victim), "precious");
  EXPECT_FALSE(fs::is_symlink(dir.path / "plot.svg"));
  EXPECT_EQ(read(dir.path / "plot.svg"), "<svg/>");
}

TEST(AtomicFile, UncommittedWriteLeavesTheOldFile) {
  TempDir dir;
  writeFileAtomically(dir.path / "t.csv", "old");
  {
    AtomicFile file(dir.path / "t.csv");
    file.write("new, half written");
  }
  EXPECT_EQ(read(dir.path / "t.csv"), "old");
  EXPECT_EQ(entries(dir.path), 1u);
}

TEST(AtomicFile, ErrorsNameTheFileAndTheReason) {
  TempDir dir;
  try {
    writeFileAtomically(dir.path / "missing" / "x", "y");
    FAIL() << "no error";
  } catch (const FileWriteError& e) {
    EXPECT_NE(std::string(e.what()).find((dir.path / "missing").string()), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos);
    EXPECT_FALSE(e.diskFull());
  }
}

TEST(AtomicFile, AFullDiskIsNamedAsSuch) {
  const FileWriteError full("cannot write x: No space left on device", ENOSPC);
  EXPECT_TRUE(full.diskFull());
}
