#pragma once
// Helpers for the DDS tests: a private domain per test, child processes with logs, temp dirs.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_util.hpp"  // env_or, build_dir

extern char** environ;

namespace reloc::test {

// A domain in 100..199 for this test and salt, held against every other test process (a lock
// file, see claim_dds_domain): two suites that ctest runs side by side once met on one domain
// and answered each other's robots. The same test and salt get the same domain back; a new test
// releases the previous test's domains.
inline int test_domain(int salt = 0) {
  struct Claim {
    std::string key;
    int domain, fd;
  };
  static std::vector<Claim> claims;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = std::string(info->test_suite_name()) + "." + info->name();
  const std::string key = name + "#" + std::to_string(salt);
  for (const auto& c : claims)
    if (c.key == key) return c.domain;
  for (auto it = claims.begin(); it != claims.end();)
    if (it->key.rfind(name + "#", 0) != 0) {
      if (it->fd >= 0) ::close(it->fd);
      it = claims.erase(it);
    } else {
      ++it;
    }
  const std::size_t start = std::hash<std::string>{}(key) + static_cast<std::size_t>(::getpid());
  int fd = -1;
  const int domain = claim_dds_domain(100, 100, start, fd);
  claims.push_back({key, domain, fd});
  return domain;
}

inline std::filesystem::path make_temp_dir(const std::string& tag) {
  auto d = std::filesystem::temp_directory_path() /
           ("reloc_" + tag + "_" + std::to_string(::getpid()) + "_" +
            std::to_string(std::chrono::steady_clock::now().time_since_epoch().count() % 1000000));
  std::filesystem::create_directories(d);
  return d;
}

// A child process whose stdout+stderr go to a log file; killed (SIGTERM, then SIGKILL) on scope exit.
class Process {
 public:
  Process(const std::vector<std::string>& args, const std::string& log_path) : log_(log_path) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Process() { stop(); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  bool started() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  // Exit code, or -1 on timeout (then the process is killed), or 128+signal.
  int wait(double timeout_s) {
    if (pid_ <= 0) return exit_code_;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      int status = 0;
      pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return exit_code_;
      }
      if (std::chrono::steady_clock::now() > end) {
        ::kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        pid_ = -1;
        exit_code_ = -1;
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  int stop(double grace_s = 10) {
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, SIGTERM);
    return wait(grace_s);
  }
  std::string log() const {
    std::ifstream f(log_);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  // Waits until the log contains `text`; false on timeout or exit.
  bool wait_for_log(const std::string& text, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (log().find(text) != std::string::npos) return true;
      int status = 0;
      if (pid_ > 0 && waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return log().find(text) != std::string::npos;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  std::string log_;
};

// Velodyne data packets in the documented byte layout (tests of the decoder and of `live`).
inline void put16(std::vector<uint8_t>& b, std::size_t off, uint16_t v) {
  b[off] = static_cast<uint8_t>(v & 0xFF);
  b[off + 1] = static_cast<uint8_t>(v >> 8);
}

// 12 blocks starting at azimuth az0 (centidegrees) stepping by step; distance(block, channel) in
// 2 mm counts, intensity = channel.
inline std::vector<uint8_t> make_velodyne_packet(uint8_t product, int az0, int step,
                                                 const std::function<uint16_t(int, int)>& distance,
                                                 uint32_t timestamp = 123456) {
  std::vector<uint8_t> b(1206, 0);  // reloc::client::kVelodynePacketSize
  for (int blk = 0; blk < 12; ++blk) {
    const std::size_t o = static_cast<std::size_t>(blk) * 100;
    put16(b, o, 0xEEFF);
    put16(b, o + 2, static_cast<uint16_t>((az0 + blk * step) % 36000));
    for (int c = 0; c < 32; ++c) {
      put16(b, o + 4 + c * 3, distance(blk, c));
      b[o + 4 + c * 3 + 2] = static_cast<uint8_t>(c);
    }
  }
  b[1200] = static_cast<uint8_t>(timestamp & 0xFF);
  b[1201] = static_cast<uint8_t>((timestamp >> 8) & 0xFF);
  b[1202] = static_cast<uint8_t>((timestamp >> 16) & 0xFF);
  b[1203] = static_cast<uint8_t>(timestamp >> 24);
  b[1204] = 0x37;
  b[1205] = product;
  return b;
}

}  // namespace reloc::test
