#include "dvlinit/train/fused_adam.hpp"

#include <ATen/Parallel.h>

#include <cmath>

namespace dvlinit::train {

FusedAdam::FusedAdam(std::vector<torch::Tensor> params, torch::optim::AdamOptions options)
    : torch::optim::Adam(std::move(params), options) {
  TORCH_CHECK(!options.amsgrad(), "FusedAdam: amsgrad is not supported");
}

torch::Tensor FusedAdam::step(LossClosure closure) {
  torch::NoGradGuard no_grad;
  torch::Tensor loss;
  if (closure) {
    at::AutoGradMode enable_grad(true);
    loss = closure();
  }
  for (auto& group : param_groups_) {
    const auto& o = static_cast<const torch::optim::AdamOptions&>(group.options());
    const float beta1 = static_cast<float>(std::get<0>(o.betas()));
    const float beta2 = static_cast<float>(std::get<1>(o.betas()));
    const float eps = static_cast<float>(o.eps()), wd = static_cast<float>(o.weight_decay());
    for (auto& p : group.params()) {
      if (!p.grad().defined()) continue;
      TORCH_CHECK(p.scalar_type() == torch::kFloat && p.is_contiguous() && p.device().is_cpu(),
                  "FusedAdam: expected contiguous float CPU parameters");
      auto& slot = state_[c10::guts::to_string(p.unsafeGetTensorImpl())];
      if (!slot) {
        auto s = std::make_unique<torch::optim::AdamParamState>();
        s->step(0);
        s->exp_avg(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        s->exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        slot = std::move(s);
      }
      auto& s = static_cast<torch::optim::AdamParamState&>(*slot);
      s.step(s.step() + 1);
      const double bc1 = 1.0 - std::pow(std::get<0>(o.betas()), static_cast<double>(s.step()));
      const double bc2 = 1.0 - std::pow(std::get<1>(o.betas()), static_cast<double>(s.step()));
      const float step_size = static_cast<float>(o.lr() / bc1);
      const float inv_sqrt_bc2 = static_cast<float>(1.0 / std::sqrt(bc2));
      const auto grad = p.grad().contiguous();
      float* w = p.data_ptr<float>();
      const float* g = grad.data_ptr<float>();
      float* m = s.exp_avg().data_ptr<float>();
      float* v = s.exp_avg_sq().data_ptr<float>();
      at::parallel_for(0, p.numel(), 1 << 15, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
          const float gi = g[i] + wd * w[i];
          m[i] = beta1 * m[i] + (1.0f - beta1) * gi;
          v[i] = beta2 * v[i] + (1.0f - beta2) * gi * gi;
          w[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + eps);
        }
      });
    }
  }
  return loss;
}

void drop_gradients(torch::optim::Optimizer& optimizer) {
  for (auto& group : optimizer.param_groups())
    for (auto& p : group.params()) p.mutable_grad().reset();
}

}  // namespace dvlinit::train
