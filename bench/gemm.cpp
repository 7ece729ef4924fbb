// bench_gemm: the machine's measured GEMM peak through LibTorch, torch::mm on
// N x N float32 (default 1024), at the given intra-op thread counts in the same
// process. For each thread count: a warm-up, then `blocks` timed blocks of
// calls lasting about 0.1 s each; reports the best and the median block
// (GFLOP/s, 2 N^3 per call). bench/gemm_python.py is the same in Python.
//   bench_gemm [N] [THREADS,...] [BLOCKS]   -> one JSON line per thread count
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  const int64_t n = argc > 1 ? std::stoll(argv[1]) : 1024;
  std::vector<int> threads;
  {
    std::stringstream s(argc > 2 ? argv[2] : "1,2");
    for (std::string t; std::getline(s, t, ',');) threads.push_back(std::stoi(t));
  }
  const int blocks = argc > 3 ? std::stoi(argv[3]) : 10;
  torch::manual_seed(1);
  const auto a = torch::randn({n, n}), b = torch::randn({n, n});
  auto c = torch::empty({n, n});
  const double flop = 2.0 * static_cast<double>(n) * n * n;
  using clock = std::chrono::steady_clock;
  for (int t : threads) {
    at::set_num_threads(t);
    // Warm-up, and the number of calls that makes a block of about 0.1 s.
    auto t0 = clock::now();
    int calls = 0;
    while (std::chrono::duration<double>(clock::now() - t0).count() < 0.2) {
      torch::mm_out(c, a, b);
      ++calls;
    }
    const int per_block = std::max(1, calls / 2);
    std::vector<double> rates;
    for (int k = 0; k < blocks; ++k) {
      t0 = clock::now();
      for (int i = 0; i < per_block; ++i) torch::mm_out(c, a, b);
      const double s = std::chrono::duration<double>(clock::now() - t0).count();
      rates.push_back(flop * per_block / s / 1e9);
    }
    std::sort(rates.begin(), rates.end());
    std::printf(
        "{\"impl\": \"dvlinit\", \"n\": %lld, \"threads\": %d, \"calls_per_block\": %d, "
        "\"blocks\": %d, "
        "\"gflops_best\": %.2f, \"gflops_median\": %.2f, \"torch\": \"%s\"}\n",
        static_cast<long long>(n), at::get_num_threads(), per_block, blocks, rates.back(),
        rates[rates.size() / 2], TORCH_VERSION);
  }
}
