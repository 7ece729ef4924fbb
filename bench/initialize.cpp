// bench_initialize: the cost of one initialization of a 25 s window from C++, the reference of
// the Python module's dvlinit.initialize (bench/initialize_python.py does the same calls from
// Python). Both cut the window of one log the same way (dvl_infer's) and time the same library
// call, pipeline::initialize_window_json (Python's adds the array checks and the dict), per
// method; median and p90 over N calls after a warm-up that loads the models.
//   bench_initialize LOG CALLS THREADS [METHODS] [SENSOR]
#include "dvlinit/pipeline/initialize.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dvlinit/logs/read.hpp"
#include "dvlinit/logs/vehicle_log.hpp"
#include "dvlinit/pipeline/neural.hpp"

int main(int argc, char** argv) try {
  if (argc < 4) {
    std::fprintf(stderr, "usage: bench_initialize LOG CALLS THREADS [METHODS] [SENSOR]\n");
    return 2;
  }
  const std::string log_spec = argv[1];
  const int calls = std::stoi(argv[2]);
  dvlinit::pipeline::set_torch_threads(std::stoi(argv[3]));
  const std::string methods = argc > 4 ? argv[4] : "physics,full";
  const std::string sensor = argc > 5 ? argv[5] : "";
  const auto log = dvlinit::logs::read_log(log_spec);
  const auto win = dvlinit::logs::log_calibration_window(log, log.rate_hz, 0.0, 25.0);
  nlohmann::ordered_json out{{"impl", "dvlinit"}, {"calls", calls}, {"samples", win.dvl.rows()}};
  std::stringstream list(methods);
  for (std::string m; std::getline(list, m, ',');) {
    const dvlinit::pipeline::WindowRequest request{m, sensor.empty() ? log.sensor : sensor, "",
                                                   false};
    std::size_t fields = 0;
    for (int i = 0; i < 5; ++i)  // warm-up (loads the models)
      fields +=
          dvlinit::pipeline::initialize_window_json(win.ref, win.dvl, win.rate_hz, request).size();
    std::vector<double> us;
    for (int i = 0; i < calls; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      fields +=
          dvlinit::pipeline::initialize_window_json(win.ref, win.dvl, win.rate_hz, request).size();
      us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(us.begin(), us.end());
    out["methods"][m] = {{"median_us", us[us.size() / 2]},
                         {"p90_us", us[us.size() * 9 / 10]},
                         {"fields", fields / static_cast<std::size_t>(calls + 5)}};
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_initialize: %s\n", e.what());
  return 1;
}
