#pragma once
/// A progress bar on stderr for long work: redrawn in place on a terminal, a
/// line every 10 % otherwise (logs stay readable), with rate and ETA.
#include <chrono>
#include <cstddef>
#include <string>

namespace dvlinit {

class Progress {
 public:
  Progress(std::string label, std::size_t total, std::string unit = "it");
  /// Advances by n and redraws at most every 0.2 s; extra goes after the bar.
  void tick(std::size_t n = 1, const std::string& extra = "");
  /// Draws the final state and a newline.
  void finish(const std::string& extra = "");
  ~Progress();

 private:
  void draw(bool final, const std::string& extra);
  std::string label_, unit_;
  std::size_t total_, done_ = 0;
  int last_decile_ = -1;
  bool tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace dvlinit
