#pragma once
// Runs the built reloc_trainer executable with arguments and captures its exit code and output.
#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "test_util.hpp"

namespace reloc::test {

inline std::string trainer_bin() { return build_dir() + "/trainer/reloc_trainer"; }

struct CmdResult {
  int rc;
  std::string output;  // stdout and stderr
};

inline CmdResult run_trainer(const std::string& args) {
  FILE* p = popen((trainer_bin() + " " + args + " 2>&1").c_str(), "r");
  if (!p) return {-1, "popen failed"};
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

}  // namespace reloc::test
