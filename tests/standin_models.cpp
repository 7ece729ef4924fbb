// Stand-in TorchScript models for tests (standin_models.hpp), compiled once for the tests that
// write them (tests/CMakeLists.txt: dvlinit_test_torch).
#include "standin_models.hpp"

#include <torch/script.h>

#include <sstream>

#include "dvlinit/models/metadata.hpp"

namespace dvlinit::test {

namespace {

/// A module with the `training` attribute eval() sets, its outputs as a [1, n] float64 buffer.
torch::jit::Module module_with_outputs(const std::string& class_name,
                                       const std::vector<double>& outputs) {
  torch::jit::Module m(c10::QualifiedName("__torch__.dvlinit_test." + class_name));
  m.register_attribute("training", c10::BoolType::get(), false);
  m.register_buffer("outputs", torch::tensor(outputs, torch::kFloat64).view({1, -1}));
  return m;
}

/// The window check of the exported models: inputs [B, 6, window] only.
std::string window_assert(const std::string& what, int window) {
  std::ostringstream s;
  s << "        assert x.dim() == 3 and x.size(1) == 6 and x.size(2) == " << window << ", \""
    << what << " expects input [B, 6, " << window << "]\"\n";
  return s.str();
}

/// The metadata every model file carries (load_torchscript checks protocol, kind, window and
/// rate_hz; the rest is what export_torchscript writes beside them, so reports show a stand-in
/// as one).
nlohmann::json metadata(const std::string& kind, int window, double rate_hz,
                        const std::string& what) {
  return {
      {"kind", kind},
      {"protocol", kProtocol},
      {"window", window},
      {"rate_hz", rate_hz},
      {"window_s", window / rate_hz},
      {"architecture", {{"uncertainty", true}, {"parameters", 0}, {"stand_in", true}}},
      {"normalisation",
       {{"input_mean", std::vector<double>(6, 0.0)}, {"input_std", std::vector<double>(6, 1.0)}}},
      {"input", "[B, 6, W]"},
      {"methods", {"forward", "predict"}},
      {"stand_in", what}};
}

/// Defines the source, smoke-runs forward and predict, saves with metadata.json.
void finish(torch::jit::Module& m, const std::string& source, const nlohmann::json& meta,
            const std::filesystem::path& file) {
  m.define(source);
  m.eval();
  {
    torch::NoGradGuard no_grad;
    const auto x = torch::zeros({2, 6, meta.at("window").get<int64_t>()});
    m.forward({x});
    m.get_method("predict")({x});
  }
  torch::jit::ExtraFilesMap extra{{models::kMetadataFile, meta.dump(2)}};
  m.save(file.string(), extra);
}

}  // namespace

/// A ResAlignNet file: forward gives euler_deg ([phi, theta, psi] of T_d^b [deg]) for every
/// window, predict those and sigma_deg.
void write_standin_resalignnet(const std::filesystem::path& file, const Vec3& euler_deg,
                               const Vec3& sigma_deg, int window, double rate_hz) {
  auto m = module_with_outputs("StandInResAlignNet", {euler_deg[0], euler_deg[1], euler_deg[2],
                                                      sigma_deg[0], sigma_deg[1], sigma_deg[2]});
  const std::string check = window_assert("ResAlignNet", window);
  const std::string src = "def forward(self, x):\n" + check +
                          "        return self.outputs[:, 0:3].expand(x.size(0), 3)\n"
                          "def predict(self, x):\n" +
                          check + "        return self.outputs.expand(x.size(0), 6)\n";
  auto meta = metadata(models::kKindResAlignNet, window, rate_hz,
                       "constant angles for tests (tests/standin_models.hpp)");
  meta["output"] = "[B, 3]: phi, theta, psi of T_d^b (deg)";
  meta["predict"] = "[B, 6]: phi, theta, psi of T_d^b (deg), then the 1-sigma of each (deg)";
  meta["sigma_scale"] = {1.0, 1.0, 1.0};
  finish(m, src, meta, file);
}

/// A DCNet file: forward gives [k (3), b (3)] for every window, predict those and their sigmas.
void write_standin_dcnet(const std::filesystem::path& file, const Vec3& k, const Vec3& b,
                         const Vec3& k_sigma, const Vec3& b_sigma, int window, double rate_hz) {
  auto m = module_with_outputs(
      "StandInDCNet", {k[0], k[1], k[2], b[0], b[1], b[2], k_sigma[0], k_sigma[1], k_sigma[2],
                       b_sigma[0], b_sigma[1], b_sigma[2]});
  const std::string check = window_assert("DCNet", window);
  const std::string src = "def forward(self, x):\n" + check +
                          "        return self.outputs[:, 0:6].expand(x.size(0), 6)\n"
                          "def predict(self, x):\n" +
                          check + "        return self.outputs.expand(x.size(0), 12)\n";
  auto meta = metadata(models::kKindDCNet, window, rate_hz,
                       "constant terms for tests (tests/standin_models.hpp)");
  meta["output"] = "[B, 6]: k_x, k_y, k_z (fraction), b_x, b_y, b_z (m/s)";
  meta["predict"] = "[B, 12]: the 6 terms, then the 1-sigma of each (fraction, m/s)";
  meta["sigma_scale"] = std::vector<double>(6, 1.0);
  finish(m, src, meta, file);
}

/// A DCNet probe: k = 0 and b = the window mean of (reference - aligned DVL), channels [0:3] minus
/// [3:6] of its input, in float64 (so the only error is the float32 rounding of the input); its
/// sigmas are `sigma` for all six. It shows which DVL (which frame) and which channel order the
/// pipeline hands DCNet.
void write_probe_dcnet(const std::filesystem::path& file, double sigma, int window,
                       double rate_hz) {
  auto m = module_with_outputs("ProbeDCNet", std::vector<double>(6, sigma));
  const std::string check = window_assert("DCNet", window);
  const std::string terms =
      "        d = (x[:, 0:3, :].double() - x[:, 3:6, :].double()).mean(2)\n"
      "        t = torch.cat([torch.zeros_like(d), d], 1)\n";
  const std::string src = "def forward(self, x):\n" + check + terms +
                          "        return t\n"
                          "def predict(self, x):\n" +
                          check + terms +
                          "        return torch.cat([t, self.outputs.expand(x.size(0), 6)], 1)\n";
  auto meta = metadata(models::kKindDCNet, window, rate_hz,
                       "probe for tests: b = mean(ref - u) (tests/standin_models.hpp)");
  meta["output"] = "[B, 6]: k = 0, b = mean over the window of reference - aligned DVL (m/s)";
  meta["sigma_scale"] = std::vector<double>(6, 1.0);
  finish(m, src, meta, file);
}

}  // namespace dvlinit::test
