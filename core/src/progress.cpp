#include "dvlinit/core/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace dvlinit {

Progress::Progress(std::string label, std::size_t total, std::string unit)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      tty_(::isatty(2) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() {
  if (!finished_ && done_ > 0 && tty_) std::fputc('\n', stderr);
}

void Progress::tick(std::size_t n, const std::string& extra) {
  done_ += n;
  const auto now = std::chrono::steady_clock::now();
  const int decile = total_ ? static_cast<int>(10 * done_ / total_) : 0;
  if (tty_ ? now - last_draw_ > std::chrono::milliseconds(200) : decile != last_decile_) {
    last_draw_ = now;
    last_decile_ = decile;
    draw(false, extra);
  }
}

void Progress::finish(const std::string& extra) {
  if (finished_) return;
  finished_ = true;
  draw(true, extra);
}

void Progress::draw(bool final, const std::string& extra) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? done_ / elapsed : 0.0;
  const double eta = rate > 0 && total_ > done_ ? (total_ - done_) / rate : 0.0;
  const double frac = total_ ? static_cast<double>(done_) / total_ : 1.0;
  constexpr int kWidth = 28;
  std::string bar(kWidth, ' ');
  for (int i = 0; i < static_cast<int>(frac * kWidth) && i < kWidth; ++i) bar[i] = '#';
  std::fprintf(stderr, "%s%s [%s] %zu/%zu %.1f %s/s %s %.0fs%s%s%s%s", tty_ ? "\r" : "",
               label_.c_str(), bar.c_str(), done_, total_, rate, unit_.c_str(),
               final ? "took" : "ETA", final ? elapsed : eta, extra.empty() ? "" : " ",
               extra.c_str(), tty_ ? "\033[K" : "", (final || !tty_) ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace dvlinit
