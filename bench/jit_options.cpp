// bench_jit_options (not built by CMake; a one-off study, figure 3): median
// single-window latency of ResAlignNet + DCNet (batch 1, 1 thread) with the
// TorchScript settings an optimizer would try, interleaved in one process
// (5 rounds x 300 calls; the median of the round medians):
//   plain, torch::jit::freeze, torch::jit::optimize_for_inference, oneDNN off
//   (setUserEnabledMkldnn(false)), the legacy graph executor.
// Build and run:
//   g++ -O2 -std=c++17 bench/jit_options.cpp -o /tmp/jit_options \
//       -I/usr/include/torch/csrc/api/include -ltorch -ltorch_cpu -lc10
//   /tmp/jit_options models/pretrained
#include <ATen/Parallel.h>
#include <torch/csrc/jit/passes/freeze_module.h>
#include <torch/csrc/jit/runtime/graph_executor.h>
#include <torch/script.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

using torch::jit::Module;

namespace {

double median_us(Module& a, Module& d, int calls) {
  const auto x = torch::randn({1, 6, 25});
  std::vector<double> us;
  for (int i = 0; i < calls; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto e = a.forward({x}).toTensor();
    d.forward({x + e.sum() * 0});  // the data dependency of the pipeline
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(us.begin(), us.end());
  return us[us.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : "models/pretrained";
  at::set_num_threads(1);
  torch::InferenceMode guard;
  enum { plain, freeze, optimize, no_onednn, legacy, n_modes };
  const char* names[n_modes] = {"plain", "freeze", "optimize_for_inference", "oneDNN off",
                                "legacy executor"};
  auto load = [&](int mode) {
    Module a = torch::jit::load(dir + "/resalignnet.pt"), d = torch::jit::load(dir + "/dcnet.pt");
    a.eval();
    d.eval();
    if (mode == freeze) a = torch::jit::freeze(a), d = torch::jit::freeze(d);
    if (mode == optimize)
      a = torch::jit::optimize_for_inference(a), d = torch::jit::optimize_for_inference(d);
    for (int i = 0; i < 30; ++i)
      median_us(a, d, 1);  // warm-up (the profiling executor specializes)
    return std::make_pair(a, d);
  };
  std::vector<std::vector<double>> rounds(n_modes);
  for (int r = 0; r < 5; ++r)
    for (int m = 0; m < n_modes; ++m) {
      if (m == no_onednn) at::globalContext().setUserEnabledMkldnn(false);
      if (m == legacy)
        torch::jit::getProfilingMode() = false, torch::jit::getExecutorMode() = false;
      auto p = load(m);
      rounds[m].push_back(median_us(p.first, p.second, 300));
      at::globalContext().setUserEnabledMkldnn(true);
      torch::jit::getProfilingMode() = true, torch::jit::getExecutorMode() = true;
    }
  for (int m = 0; m < n_modes; ++m) {
    std::sort(rounds[m].begin(), rounds[m].end());
    std::printf("%-24s %.0f us\n", names[m], rounds[m][rounds[m].size() / 2]);
  }
}
