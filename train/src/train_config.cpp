#include "dvlinit/train/train_config.hpp"

#include <cmath>
#include <filesystem>

namespace dvlinit::train {

Validity TrainConfig::check() const {
  if (data.empty()) return InvalidValue{"data", "expected a pack file (from dvl_pack)"};
  if (out.empty() && resume.empty()) return InvalidValue{"out", "expected a run folder"};
  if (!out.empty() && !resume.empty()) {
    // Both name the run folder; two different ones leave it unclear where the run goes.
    auto norm = [](const std::string& p) {
      std::string s = std::filesystem::path(p).lexically_normal().string();
      while (s.size() > 1 && s.back() == '/') s.pop_back();
      return s;
    };
    if (norm(out) != norm(resume))
      return InvalidValue{"resume",
                          "expected the run folder of out (" + out + ") or no out, got " + resume};
  }
  if (epochs < 1) return InvalidValue{"epochs", "expected at least 1"};
  if (batch_size < 1) return InvalidValue{"batch_size", "expected at least 1"};
  if (!(lr > 0)) return InvalidValue{"lr", "expected a positive learning rate"};
  if (optimizer != "adam" && optimizer != "sgd")
    return InvalidValue{"optimizer",
                        "expected adam or sgd (plain SGD, no momentum), got '" + optimizer + "'"};
  if (!(weight_decay >= 0)) return InvalidValue{"weight_decay", "expected >= 0"};
  if (!(clip_norm >= 0)) return InvalidValue{"clip_norm", "expected >= 0 (0 turns clipping off)"};
  if (schedule != "cosine" && schedule != "step" && schedule != "constant")
    return InvalidValue{"schedule", "expected cosine, step or constant, got '" + schedule + "'"};
  if (step_epochs < 1) return InvalidValue{"step_epochs", "expected at least 1"};
  if (!(step_gamma > 0 && step_gamma <= 1))
    return InvalidValue{"step_gamma", "expected a factor in (0, 1]"};
  if (!(lr_min >= 0 && lr_min <= lr)) return InvalidValue{"lr_min", "expected 0 <= lr_min <= lr"};
  if (patience < 1) return InvalidValue{"patience", "expected at least 1"};
  if (val_trajectories.empty())
    return InvalidValue{"val_trajectories", "expected at least one trajectory"};
  if (seed < 0) return InvalidValue{"seed", "expected a non-negative integer"};
  if (threads < 0) return InvalidValue{"threads", "expected >= 0 (0: all cores)"};
  if (!(max_epoch_fraction > 0 && max_epoch_fraction <= 1))
    return InvalidValue{"max_epoch_fraction", "expected (0, 1]"};
  return dist.check();
}

double learning_rate(const TrainConfig& c, int epoch) {
  if (c.schedule == "constant") return c.lr;
  if (c.schedule == "step") return c.lr * std::pow(c.step_gamma, epoch / c.step_epochs);
  const double t = static_cast<double>(epoch) / c.epochs;  // epoch 0 at lr, never quite lr_min
  return c.lr_min + 0.5 * (c.lr - c.lr_min) * (1.0 + std::cos(3.14159265358979323846 * t));
}

}  // namespace dvlinit::train
