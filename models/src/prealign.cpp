#include "dvlinit/models/prealign.hpp"

#include <torch/csrc/jit/runtime/graph_executor.h>

namespace dvlinit::models {

// Q0 = I + K + K^2 / (1 + c) with K = [a x b]_x, c = a . b: the rotation about a x b that
// carries the unit vector a onto b (Rodrigues). 1 + c is kept from 0 for anti-parallel means;
// |K^2| / (1 + c) = 1 - c stays bounded there.
const char* const kPrealignSource = R"(def _prealign(self, x: Tensor) -> Tuple[Tensor, Tensor]:
        a = x[:, 3:6, :].mean(2)
        b = x[:, 0:3, :].mean(2)
        a = a / ((a * a).sum(1, keepdim=True).sqrt() + 1e-12)
        b = b / ((b * b).sum(1, keepdim=True).sqrt() + 1e-12)
        v = torch.cross(a, b, dim=1)
        c = (a * b).sum(1)
        z = torch.zeros_like(c)
        k = torch.stack([z, -v[:, 2], v[:, 1], v[:, 2], z, -v[:, 0], -v[:, 1], v[:, 0], z], 1).view(-1, 3, 3)
        eye = torch.eye(3, dtype=x.dtype, device=x.device).unsqueeze(0)
        q = eye + k + torch.bmm(k, k) / (1.0 + c).clamp_min(1e-6).view(-1, 1, 1)
        return torch.cat([x[:, 0:3, :], torch.bmm(q, x[:, 3:6, :])], 1), q
def _compose(self, e: Tensor, q: Tensor) -> Tensor:
        r = e * 0.017453292519943295
        cf = torch.cos(r[:, 0])
        sf = torch.sin(r[:, 0])
        ct = torch.cos(r[:, 1])
        st = torch.sin(r[:, 1])
        cp = torch.cos(r[:, 2])
        sp = torch.sin(r[:, 2])
        m = torch.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
                         sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
                         -st, ct * sf, ct * cf], 1).view(-1, 3, 3)
        t = torch.bmm(m, q)
        pitch = torch.atan2((-t[:, 2, 0]).clamp(-1.0, 1.0), torch.hypot(t[:, 2, 1], t[:, 2, 2]))
        roll = torch.atan2(t[:, 2, 1], t[:, 2, 2])
        cr = torch.cos(roll)
        sr = torch.sin(roll)
        yaw = torch.atan2(t[:, 0, 2] * sr - t[:, 0, 1] * cr, t[:, 1, 1] * cr - t[:, 1, 2] * sr)
        return torch.stack([roll, pitch, yaw], 1) * 57.29577951308232
)";

namespace {
// The methods run as written, without the graph executor's optimization. Once the executor has
// profiled a method's first calls in a process, it runs an optimized graph whose backward comes
// from symbolic gradients instead of each operation's own, and they round differently: a
// training run resumed from a checkpoint (whose first steps are the process's first calls)
// would not repeat the uninterrupted run bit for bit.
torch::IValue run(torch::jit::Module& m, const std::string& method,
                  std::vector<torch::IValue> args) {
  torch::jit::GraphOptimizerEnabledGuard as_written(false);
  return m.get_method(method)(std::move(args));
}
}  // namespace

torch::jit::Module prealign_module() {
  torch::jit::Module m(c10::QualifiedName("__torch__.dvlinit.Prealign"));
  m.define(kPrealignSource);
  return m;
}

std::pair<torch::Tensor, torch::Tensor> prealign_inputs(torch::jit::Module& m,
                                                        const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 3 && x.size(1) == 6, "prealign: expected input [B, 6, W], got ",
              x.sizes());
  const auto out = run(m, "_prealign", {x}).toTuple();
  return {out->elements()[0].toTensor(), out->elements()[1].toTensor()};
}

torch::Tensor compose_prealigned(torch::jit::Module& m, const torch::Tensor& e_deg,
                                 const torch::Tensor& q) {
  return run(m, "_compose", {e_deg, q}).toTensor();
}

}  // namespace dvlinit::models
