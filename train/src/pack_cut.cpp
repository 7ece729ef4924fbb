/// Cutting a pack's windows (PROTOCOL section 6): the layout of the file, and per draw:
/// apply_etc over the whole trajectory -> the DVL aligned as DCNet sees it -> windows.
#include "pack_cut.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/so3.hpp"
#include "pack_sources.hpp"

namespace dvlinit::train {

namespace {

std::size_t window_count(std::size_t samples, int window, int stride) {
  if (samples < static_cast<std::size_t>(window)) return 0;
  return (samples - static_cast<std::size_t>(window)) / static_cast<std::size_t>(stride) + 1;
}

}  // namespace

namespace detail {

Layout plan(const PackConfig& cfg, const std::vector<Trajectory>& trajs) {
  Layout l;
  l.rate_hz = trajs.front().rate_hz;
  for (const Trajectory& t : trajs)
    if (std::abs(t.rate_hz - l.rate_hz) > 1e-6 * l.rate_hz)
      throw DataError(t.source, 0, 0,
                      "a sample rate of " + format_double(l.rate_hz) + " Hz (that of " +
                          trajs.front().source + ", one file has one window length), found " +
                          format_double(t.rate_hz) + " Hz");
  l.window = static_cast<int>(std::lround(cfg.window_s * l.rate_hz));
  l.stride = static_cast<int>(std::lround(cfg.stride_s * l.rate_hz));
  if (l.window < 2)
    throw ConfigError("window_s = " + format_double(cfg.window_s) + " s at " +
                      format_double(l.rate_hz) + " Hz is " + std::to_string(l.window) +
                      " samples; expected at least 2");
  if (l.stride < 1)
    throw ConfigError("stride_s = " + format_double(cfg.stride_s) + " s at " +
                      format_double(l.rate_hz) + " Hz is less than one sample");
  for (const Trajectory& t : trajs) {
    // With stagger, the windows of a draw start up to stride - 1 samples late.
    const std::size_t late = cfg.stagger ? static_cast<std::size_t>(l.stride - 1) : 0;
    const std::size_t n = t.size() > late ? window_count(t.size() - late, l.window, l.stride) : 0;
    if (n == 0)
      spdlog::warn("{}: {} samples, shorter than one window of {}; skipped", t.source, t.size(),
                   l.window);
    l.windows_per_traj.push_back(n);
    l.draws_per_traj.push_back(draws_of(cfg, t.id));
    l.n_windows += n * static_cast<std::size_t>(l.draws_per_traj.back());
  }
  if (l.n_windows == 0)
    throw ConfigError("no trajectory has a full window of " + std::to_string(l.window) +
                      " samples; nothing to pack");
  if (l.n_windows > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw ConfigError("too many windows (" + std::to_string(l.n_windows) + ") for one file");
  return l;
}

DrawWindows draw_windows(const PackConfig& cfg, noise::BaseVelocity base,
                         const AlignModel& align_model, const Trajectory& traj,
                         const noise::Etc& etc, std::size_t d, int j, std::size_t n_win,
                         const Layout& l) {
  const auto W = static_cast<std::size_t>(l.window);
  const bool dcnet = cfg.kind == kPackDCNet;
  const std::uint64_t seed = noise::derive_seed(static_cast<std::uint64_t>(cfg.seed), etc.name,
                                                traj.id, noise::Role::train);
  const noise::NoisedInputs noised = noise::apply_etc(traj, etc, seed, base);
  const std::size_t first = cfg.stagger ? static_cast<std::size_t>(j % l.stride) : 0;
  auto start = [&](std::size_t w) { return first + w * static_cast<std::size_t>(l.stride); };
  Series3 dvl = noised.v_d_meas;
  Vec3 r_deg = Vec3::Zero();
  std::vector<Vec3> window_r_deg;  // per window, when a model aligns each window
  if (dcnet && align_model) {
    for (std::size_t w = 0; w < n_win; ++w) {
      const auto s0 = static_cast<Eigen::Index>(start(w));
      const auto n = static_cast<Eigen::Index>(W);
      const Mat3 T_hat =
          align_model(noised.v_b_ref.middleRows(s0, n), noised.v_d_meas.middleRows(s0, n));
      // Windows overlap: each keeps its own aligned copy in the buffer below.
      window_r_deg.push_back(log_so3(etc.T_d_to_b().transpose() * T_hat) * kRadToDeg);
    }
  } else if (dcnet) {
    // u = T_hat v_d_meas with a slightly wrong alignment, as ResAlignNet would give.
    r_deg = align_perturbation_deg(static_cast<std::uint64_t>(cfg.seed), etc.name, traj.id,
                                   cfg.align_perturb_deg);
    const Mat3 T_hat = etc.T_d_to_b() * exp_so3(r_deg * kDegToRad);
    dvl = noised.v_d_meas * T_hat.transpose();
  }
  DrawWindows out;
  out.n = n_win;
  out.inputs.resize(n_win * 6 * W);
  for (std::size_t w = 0; w < n_win; ++w)
    for (int c = 0; c < 3; ++c)
      for (std::size_t k = 0; k < W; ++k) {
        const auto row = static_cast<Eigen::Index>(start(w) + k);
        out.inputs[(w * 6 + c) * W + k] = static_cast<float>(noised.v_b_ref(row, c));
        out.inputs[(w * 6 + 3 + c) * W + k] = static_cast<float>(
            window_r_deg.empty() ? dvl(row, c)
                                 : (etc.T_d_to_b() * exp_so3(window_r_deg[w] * kDegToRad) *
                                    noised.v_d_meas.row(row).transpose())[c]);
      }
  out.euler.resize(n_win * 3);
  out.scale.resize(n_win * 3);
  out.bias.resize(n_win * 4);
  out.perturb.resize(n_win * 3);
  out.trajectory.assign(n_win, traj.id);
  out.etc_index.assign(n_win, static_cast<std::int32_t>(d));
  out.start_index.resize(n_win);
  for (std::size_t w = 0; w < n_win; ++w) {
    for (int a = 0; a < 3; ++a) {
      out.euler[w * 3 + a] = static_cast<float>(etc.euler_deg[a]);
      out.scale[w * 3 + a] = static_cast<float>(etc.scale_pct[a] / 100.0);
      out.perturb[w * 3 + a] =
          static_cast<float>(window_r_deg.empty() ? r_deg[a] : window_r_deg[w][a]);
    }
    for (int a = 0; a < 4; ++a) out.bias[w * 4 + a] = static_cast<float>(etc.bias_beam[a]);
    out.start_index[w] = static_cast<std::int32_t>(start(w));
  }
  return out;
}

}  // namespace detail

Vec3 align_perturbation_deg(std::uint64_t seed, const std::string& etc_name, int trajectory_id,
                            double std_deg) {
  std::mt19937_64 rng(
      noise::derive_seed(seed, "align/" + etc_name, trajectory_id, noise::Role::train));
  std::normal_distribution<double> n01(0.0, 1.0);
  Vec3 r;
  for (int a = 0; a < 3; ++a) r[a] = std_deg * n01(rng);
  return r;
}

}  // namespace dvlinit::train
