#include "early_stopping.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "checkpoint.hpp"
#include "dvlinit/core/atomic_file.hpp"

namespace dvlinit::train::detail {

namespace {

constexpr const char* kBest = "best.pt";

void save_module_atomic(torch::nn::Module& module, const std::filesystem::path& file) {
  torch::serialize::OutputArchive archive;
  module.save(archive);
  PendingFile out(file);
  archive.save_to(out.write_path().string());
  out.commit();
}

void load_module(torch::nn::Module& module, const std::filesystem::path& file) {
  torch::serialize::InputArchive archive;
  archive.load_from(file.string());
  module.load(archive);
}

}  // namespace

bool early_stop(Run& r, RunState& st, int epoch, double val_loss) {
  if (!std::isfinite(val_loss))
    throw std::runtime_error("validation loss is not finite at epoch " + std::to_string(epoch + 1));
  if (val_loss < st.best_val) {
    st.best_val = val_loss;
    st.best_epoch = epoch + 1;
    st.bad_epochs = 0;
    if (r.dist.is_root()) save_module_atomic(*r.task.module, r.dir / kBest);
    return false;
  }
  if (++st.bad_epochs < r.cfg.patience) return false;
  spdlog::info("early stop: no validation improvement for {} epochs (best {:.5g} at epoch {})",
               r.cfg.patience, st.best_val, st.best_epoch);
  return true;
}

std::filesystem::path export_best(Run& r, const RunState& st, const nlohmann::json& metadata) {
  auto& module = *r.task.module;
  load_module(module, r.dir / kBest);
  module.eval();
  nlohmann::json meta = metadata;
  if (r.task.finalize) {
    torch::NoGradGuard no_grad;
    meta["calibration"] = r.task.finalize(r.val_set);
  }
  meta["training"]["best_epoch"] = st.best_epoch;
  meta["training"]["best_val_loss"] = st.best_val;
  meta["training"]["config"] = resume_key(r.cfg);
  meta["training"]["world_size"] = r.dist.size();
  const auto file = r.dir / (r.task.kind + ".pt");
  r.task.export_model(meta, file);
  spdlog::info("exported the best model (epoch {}, validation loss {:.5g}) to {}", st.best_epoch,
               st.best_val, file.string());
  return file;
}

}  // namespace dvlinit::train::detail
