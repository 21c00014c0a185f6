#pragma once
// Helpers shared by the test suites: scratch directories and paths to the build and shared data.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

namespace reloc::test {

// A fresh directory under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag = "reloc") {
    std::random_device rd;
    path_ =
        std::filesystem::temp_directory_path() / (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string str(const std::string& rel = "") const { return (path_ / rel).string(); }

 private:
  std::filesystem::path path_;
};

// A DDS domain in [first, first + count) that no other test process holds: starting at `start`,
// the first whose lock file (under the temp dir) this call can flock. The lock lasts until `fd` is
// closed or the process exits (O_CLOEXEC: servers started by the test do not inherit it), so
// suites that ctest runs in parallel never share a domain. All taken: `start` unlocked (fd -1).
inline int claim_dds_domain(int first, int count, std::size_t start, int& fd) {
  fd = -1;
  for (int k = 0; k < count; ++k) {
    const int d = first + static_cast<int>((start + static_cast<std::size_t>(k)) % static_cast<std::size_t>(count));
    const auto lock = std::filesystem::temp_directory_path() / ("reloc-test-domain-" + std::to_string(d) + ".lock");
    const int f = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (f < 0) continue;
    if (::flock(f, LOCK_EX | LOCK_NB) == 0) {
      fd = f;
      return d;
    }
    ::close(f);
  }
  return first + static_cast<int>(start % static_cast<std::size_t>(count));
}

// A variable that is unset or empty gives the fallback.
inline std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return (v && *v) ? v : fallback;
}
inline std::string build_dir() { return env_or("RELOC_BUILD_DIR", "."); }
inline std::string shared_data() { return env_or("RELOC_SHARED_DATA", "../shared/data"); }

}  // namespace reloc::test
