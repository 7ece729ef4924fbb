#pragma once
/// The default intra-op thread count of the tools and the trainer.
#include <thread>

namespace dvlinit {

/// All cores (1 when the count is unknown).
inline int default_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n ? static_cast<int>(n) : 1;
}

}  // namespace dvlinit
