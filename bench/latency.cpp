// bench_latency: single-window latency of the whole neural pipeline (ResAlignNet
// then DCNet, batch 1) through the exported TorchScript, median and p99 over N
// calls, plus batched throughput at batch 256. Compare with bench/latency_python.py.
#include <ATen/Parallel.h>
#include <torch/script.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/pipeline/neural.hpp"

int main(int argc, char** argv) {
  const std::string dir =
      argc > 1 ? argv[1]
               : dvlinit::shipped_path(dvlinit::kPretrainedModels, "argument 1 (a models folder)")
                     .string();
  const int calls = argc > 2 ? std::stoi(argv[2]) : 1000;
  const int threads = argc > 3 ? std::stoi(argv[3]) : 1;
  at::set_num_threads(threads);
  dvlinit::pipeline::NeuralInitializer net(dir + "/resalignnet.pt", dir + "/dcnet.pt");
  const int w = net.window();
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0.0, 0.05);
  dvlinit::Series3 ref(w, 3), dvl(w, 3);
  for (int i = 0; i < w; ++i) {
    ref.row(i) << 2.0 + n(rng), n(rng), n(rng);
    dvl.row(i) << 2.0 + n(rng), 0.1 + n(rng), n(rng);
  }
  for (int i = 0; i < 20; ++i) net.full(ref, dvl);  // warm-up
  std::vector<double> us;
  for (int i = 0; i < calls; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    net.full(ref, dvl);
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(us.begin(), us.end());
  // Batched: the raw modules at batch 256 (windows/s through both networks).
  auto ra = torch::jit::load(dir + "/resalignnet.pt"), dc = torch::jit::load(dir + "/dcnet.pt");
  ra.eval();
  dc.eval();
  torch::InferenceMode guard;
  const auto x = torch::randn({256, 6, w});
  for (int i = 0; i < 3; ++i) dc.forward({ra.forward({x}).toTensor().sum() * 0 + x});
  const int reps = 20;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < reps; ++i) {
    const auto e = ra.forward({x}).toTensor();
    dc.forward({x + e.sum() * 0});  // the data dependency of the pipeline, at no cost
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "{\"impl\": \"dvlinit\", \"threads\": %d, \"calls\": %d, \"median_us\": %.1f, \"p99_us\": "
      "%.1f, "
      "\"batch256_windows_per_s\": %.1f}\n",
      threads, calls, us[us.size() / 2], us[static_cast<std::size_t>(0.99 * (us.size() - 1))],
      reps * 256 / s);
}
