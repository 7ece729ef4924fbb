// Runs the installed pretrained models, found through the package's data folder, on a synthetic
// window with the whole neural initialization, and calls into the trainer: every Torch-side
// target of the installed package links and works.
//
// With --models-io IN OUT it instead runs the raw TorchScript methods (forward, and predict when
// the file has it) of both installed models on the input tensor of IN and writes their outputs
// to OUT, for compare_models.py to check against Python's torch.jit.load of the same files.
// IN: "B C W" then the B*C*W float32 values (row-major); OUT: one line per model and method,
// "<kind> <method> <ndim> <dims...> <values...>", the values with 9 significant digits (exact for
// a float32).
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <dvlinit/core/data_dir.hpp>
#include <dvlinit/models/torchscript_io.hpp>
#include <dvlinit/pipeline/neural.hpp>
#include <dvlinit/pipeline/parameter_files.hpp>
#include <dvlinit/train/trainer.hpp>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

/// The input tensor [B, C, W] of a --models-io file; throws when it is malformed.
torch::Tensor read_input(const std::string& file) {
  std::ifstream in(file);
  int64_t b = 0, c = 0, w = 0;
  if (!(in >> b >> c >> w) || b <= 0 || c <= 0 || w <= 0)
    throw std::runtime_error(file + ": expected the shape 'B C W' first");
  std::vector<float> values(static_cast<size_t>(b * c * w));
  for (float& v : values)
    if (!(in >> v)) throw std::runtime_error(file + ": expected B*C*W values");
  return torch::from_blob(values.data(), {b, c, w}, torch::kFloat32).clone();
}

/// One line of OUT: the output of `method` of `model` on x.
void write_output(std::ofstream& out, const std::string& kind, const std::string& method,
                  torch::jit::Module& model, const torch::Tensor& x) {
  const torch::Tensor y = model.get_method(method)({x}).toTensor().contiguous().to(torch::kFloat32);
  out << kind << ' ' << method << ' ' << y.dim();
  for (const int64_t d : y.sizes()) out << ' ' << d;
  const float* p = y.data_ptr<float>();
  char buf[32];
  for (int64_t i = 0; i < y.numel(); ++i) {
    std::snprintf(buf, sizeof buf, " %.9g", static_cast<double>(p[i]));
    out << buf;
  }
  out << '\n';
}

int models_io(const std::filesystem::path& models, const std::string& in_file,
              const std::string& out_file) {
  torch::set_num_threads(1);  // as compare_models.py: the same order of the sums
  torch::NoGradGuard no_grad;
  const torch::Tensor x = read_input(in_file);
  std::ofstream out(out_file);
  for (const std::string kind : {"resalignnet", "dcnet"}) {
    auto model = dvlinit::models::load_torchscript(models / (kind + ".pt"), kind).module;
    for (const std::string method : {"forward", "predict"})
      if (model.find_method(method)) write_output(out, kind, method, model, x);
  }
  out.close();
  if (!out) throw std::runtime_error(out_file + ": cannot write the outputs");
  std::cout << "consumer_neural: the outputs of " << models.string() << " on " << in_file
            << " written to " << out_file << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dvlinit;
  // This program is not an installed tool: run.sh names the installed data folder in
  // DVLINIT_DATA_DIR.
  const auto models = shipped_path(kPretrainedModels, "consumer_neural");
  if (argc == 4 && std::string(argv[1]) == "--models-io") {
    try {
      return models_io(models, argv[2], argv[3]);
    } catch (const std::exception& e) {
      std::cerr << "consumer_neural: " << e.what() << "\n";
      return 1;
    }
  }
  if (argc != 1) {
    std::cerr << "usage: consumer_neural [--models-io IN OUT]\n";
    return 2;
  }
  const auto priors =
      pipeline::load_profile(shipped_path(kSensorProfiles, "consumer_neural") / "akit.toml");
  const pipeline::NeuralInitializer net(models / "resalignnet.pt", models / "dcnet.pt",
                                        pipeline::NeuralOptions{priors});
  const Mat3 T = euler_deg_to_matrix(Vec3(0.5, -1.0, 2.0));
  Series3 v_b(net.window(), 3);
  for (int i = 0; i < net.window(); ++i)
    v_b.row(i) << 2.0, 0.1 * std::sin(0.1 * i), 0.05 * std::cos(0.07 * i);
  const Series3 v_d = v_b * T;  // v_d = T^T v_b, row by row
  const pipeline::Correction c = net.full(v_b, v_d);
  const Vec3 e = c.euler_deg(), s = c.euler_sigma_deg();
  std::cout << "consumer_neural: " << models.string() << ": euler [" << e.transpose() << "] +- ["
            << s.transpose() << "] deg, k [" << c.k.transpose() << "]\n";
  train::TrainConfig cfg;
  const bool ok = c.T_d_to_b && c.has_covariance && e.allFinite() && s.allFinite() &&
                  c.k.allFinite() && c.b.allFinite() && train::learning_rate(cfg, 0) == cfg.lr;
  return ok ? 0 : 1;
}
