// Runs the installed pretrained models, found through the package's data folder, on a synthetic
// window with the whole neural initialization, and calls into the trainer: every Torch-side
// target of the installed package links and works.
#include <cmath>
#include <dvlinit/core/data_dir.hpp>
#include <dvlinit/pipeline/neural.hpp>
#include <dvlinit/pipeline/parameter_files.hpp>
#include <dvlinit/train/trainer.hpp>
#include <iostream>

int main() {
  using namespace dvlinit;
  // This program is not an installed tool: run.sh names the installed data folder in
  // DVLINIT_DATA_DIR.
  const auto models = shipped_path(kPretrainedModels, "consumer_neural");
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
