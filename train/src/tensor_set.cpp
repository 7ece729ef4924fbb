#include "dvlinit/train/tensor_set.hpp"

#include <string>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/noise/noise_model.hpp"

namespace dvlinit::train {

TensorSet TensorSet::select(const torch::Tensor& index) const {
  return {inputs.index_select(0, index), euler_deg.index_select(0, index),
          trajectory.index_select(0, index),
          terms.defined() ? terms.index_select(0, index) : torch::Tensor()};
}

TensorSet to_tensors(const PackData& p) {
  const auto n = static_cast<int64_t>(p.n);
  TensorSet s;
  s.inputs =
      torch::from_blob(const_cast<float*>(p.inputs.data()), {n, 6, p.window}, torch::kFloat32)
          .clone();
  s.euler_deg =
      torch::from_blob(const_cast<float*>(p.euler_deg.data()), {n, 3}, torch::kFloat32).clone();
  s.trajectory =
      torch::from_blob(const_cast<std::int32_t*>(p.trajectory.data()), {n}, torch::kInt32).clone();
  s.terms = torch::empty({n, 6}, torch::kFloat32);
  auto t = s.terms.accessor<float, 2>();
  for (int64_t i = 0; i < n; ++i) {
    noise::Etc etc;
    etc.name = "window";
    for (int a = 0; a < 3; ++a) {
      etc.euler_deg[a] = p.euler_deg[3 * i + a];
      etc.scale_pct[a] = 100.0 * p.scale[3 * i + a];
    }
    for (int a = 0; a < 4; ++a) etc.bias_beam[a] = p.bias_beam[4 * i + a];
    const noise::TrueTerms tt = noise::true_terms(etc);
    for (int a = 0; a < 3; ++a) {
      t[i][a] = static_cast<float>(tt.k[a]);
      t[i][3 + a] = static_cast<float>(tt.b[a]);
    }
  }
  return s;
}

std::pair<TensorSet, TensorSet> split_by_trajectory(const TensorSet& all,
                                                    const std::vector<int>& val_ids) {
  auto is_val = torch::zeros({all.size()}, torch::kBool);
  for (int id : val_ids) is_val |= all.trajectory.eq(id);
  const auto val_idx = torch::nonzero(is_val).squeeze(1);
  const auto train_idx = torch::nonzero(is_val.logical_not()).squeeze(1);
  std::string ids;
  for (int id : val_ids) ids += (ids.empty() ? "" : ",") + std::to_string(id);
  if (val_idx.numel() == 0)
    throw ConfigError("val_trajectories: no window of trajectories " + ids + " in the pack");
  if (train_idx.numel() == 0)
    throw ConfigError("val_trajectories: " + ids +
                      " hold every window; nothing is left to train on");
  return {all.select(train_idx), all.select(val_idx)};
}

std::pair<std::vector<double>, std::vector<double>> channel_stats(const torch::Tensor& inputs) {
  const auto x = inputs.to(torch::kFloat64);
  const auto mean = x.mean(std::vector<int64_t>{0, 2});
  const auto sd = x.std(std::vector<int64_t>{0, 2}, /*unbiased=*/true).clamp_min(1e-6).contiguous();
  std::vector<double> m(mean.data_ptr<double>(), mean.data_ptr<double>() + mean.numel());
  std::vector<double> s(sd.data_ptr<double>(), sd.data_ptr<double>() + sd.numel());
  return {m, s};
}

}  // namespace dvlinit::train
