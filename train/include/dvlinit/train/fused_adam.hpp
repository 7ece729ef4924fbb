#pragma once
/// Adam with the update of each parameter in one pass over memory.
///
/// torch::optim::Adam (LibTorch 1.13) updates a parameter with nine tensor operations, three of
/// which allocate a parameter-sized temporary: about 25 passes over 15 MB per step for
/// ResAlignNet, which at batch 64 cost as much as the forward pass. FusedAdam does the same
/// arithmetic (L2 weight decay added to the gradient, bias-corrected moments, eps added after
/// the square root, as torch::optim::Adam) element by element: it reads the parameter, its
/// gradient and the two moments once and writes them back once, with no allocation.
///
/// It keeps torch::optim::Adam's state (AdamParamState), so checkpoints written by either load
/// into the other. The results agree with torch::optim::Adam to float rounding (the operations
/// are evaluated in another order), and are deterministic for any thread count: each element is
/// updated on its own. `amsgrad` is not supported (the constructor refuses it).
#include <torch/torch.h>

#include <vector>

namespace dvlinit::train {

class FusedAdam : public torch::optim::Adam {
 public:
  FusedAdam(std::vector<torch::Tensor> params, torch::optim::AdamOptions options);
  torch::Tensor step(LossClosure closure = nullptr) override;
};

/// Drops the gradients instead of zeroing them (PyTorch's `zero_grad(set_to_none=True)`): the
/// next backward pass then writes each gradient into a fresh tensor instead of adding it to a
/// zeroed one.
void drop_gradients(torch::optim::Optimizer& optimizer);

}  // namespace dvlinit::train
