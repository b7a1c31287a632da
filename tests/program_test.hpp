#pragma once
// A test fixture that runs one of the project's programs as a user would (through the shell, in a
// scratch directory of its own per test), for the CLI, morph and experiment-runner tests.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace sm::testing {

class ProgramTest : public ::testing::Test {
 protected:
  /// program: the executable's path; prefix: the scratch directory's name prefix.
  ProgramTest(std::string program, std::string prefix) : program_(std::move(program)), prefix_(std::move(prefix)) {}
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           (prefix_ + std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  /// A path in the scratch directory.
  std::string p(const std::string& name) const { return (dir_ / name).string(); }
  /// Runs the program with args; returns its exit code (-1 if it did not exit); stdout and stderr
  /// together in out_.
  int run(const std::string& args) {
    const std::string log = p("log.txt");
    const std::string cmd = program_ + " " + args + " > " + log + " 2>&1";
    const int st = std::system(cmd.c_str());
    std::ifstream in(log);
    out_.assign(std::istreambuf_iterator<char>(in), {});
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  std::filesystem::path dir_;
  std::string out_;

 private:
  std::string program_, prefix_;
};

}  // namespace sm::testing
