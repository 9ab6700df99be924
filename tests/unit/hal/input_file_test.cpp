#include "hal/input_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>

namespace forklift::hal {
namespace {

class InputFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = "/tmp/forklift-input-file-" + std::to_string(::getpid());
    ::mkdir(dir_.c_str(), 0700);
  }
  void TearDown() override {
    ::unlink((dir_ + "/f").c_str());
    ::rmdir(dir_.c_str());
  }
  std::string dir_;
};

TEST_F(InputFile, ARegularFileWithinTheLimitIsFine) {
  { std::ofstream(dir_ + "/f") << "0123456789"; }
  EXPECT_EQ(input_file_problem(dir_ + "/f", "scan file"), std::nullopt);
  EXPECT_EQ(input_file_problem(dir_ + "/f", "scan file", 10), std::nullopt);
  EXPECT_EQ(input_file_problem(dir_ + "/f", "scan file", 9), "is 10 bytes, more than 9 bytes");
  EXPECT_EQ(input_file_problem(dir_ + "/f", "scan file", 0), std::nullopt);  // no limit
}

TEST_F(InputFile, DirectoriesDevicesAndMissingFilesAreNamed) {
  EXPECT_EQ(input_file_problem(dir_, "candump log"), "is a directory, not a candump log");
  EXPECT_EQ(input_file_problem("/dev/null", "candump log"), "is not a regular file");
  EXPECT_EQ(input_file_problem(dir_ + "/none", "candump log"),
            "cannot be read (No such file or directory)");
}

TEST_F(InputFile, AFileThisProcessMayNotReadIsNamed) {
  if (::geteuid() == 0) {
    // Root reads a mode-000 file; drop to nobody's rights for the open.
    { std::ofstream(dir_ + "/f") << "x"; }
    ASSERT_EQ(::chmod((dir_ + "/f").c_str(), 0000), 0);
    ASSERT_EQ(::chmod(dir_.c_str(), 0755), 0);
    ASSERT_EQ(::seteuid(65534), 0);
    const auto problem = input_file_problem(dir_ + "/f", "scan file");
    ASSERT_EQ(::seteuid(0), 0);
    EXPECT_EQ(problem, "cannot be read (Permission denied)");
    return;
  }
  { std::ofstream(dir_ + "/f") << "x"; }
  ASSERT_EQ(::chmod((dir_ + "/f").c_str(), 0000), 0);
  EXPECT_EQ(input_file_problem(dir_ + "/f", "scan file"), "cannot be read (Permission denied)");
}

}  // namespace
}  // namespace forklift::hal
