#pragma once
#include <stdexcept>
#include <string>

namespace reloc {

// Every reader throws this on bad input, naming the file and (where it has one) the line.
class IoError : public std::runtime_error {
 public:
  IoError(const std::string& file, long line, const std::string& what)
      : std::runtime_error(format(file, line, what)), file_(file), line_(line) {}
  const std::string& file() const { return file_; }
  long line() const { return line_; }

 private:
  static std::string format(const std::string& f, long l, const std::string& w) {
    return l > 0 ? f + ":" + std::to_string(l) + ": " + w : f + ": " + w;
  }
  std::string file_;
  long line_;
};

}  // namespace reloc
