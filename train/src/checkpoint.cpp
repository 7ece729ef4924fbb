#include "checkpoint.hpp"

#include <spdlog/spdlog.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "metrics_csv.hpp"

namespace dvlinit::train::detail {

namespace {

constexpr const char* kCheckpoint = "checkpoint.pt";

torch::Tensor string_tensor(const std::string& s) {
  auto t = torch::empty({static_cast<int64_t>(s.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr(), s.data(), s.size());
  return t;
}

std::string tensor_string(const torch::Tensor& t) {
  const auto c = t.contiguous();
  return std::string(static_cast<const char*>(c.data_ptr()), static_cast<std::size_t>(c.numel()));
}

/// The bytes of checkpoint.pt as rank 0 reads them, on every rank.
std::string checkpoint_bytes(Run& r) {
  const auto ck = r.dir / kCheckpoint;
  std::string bytes;
  r.dist.agree([&] {
    if (!r.dist.is_root()) return;
    if (!std::filesystem::exists(ck))
      throw std::runtime_error(ck.string() + ": expected a checkpoint to resume from, none exists");
    std::ifstream in(ck, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) throw std::runtime_error(ck.string() + ": could not be read");
  });
  return r.dist.broadcast_bytes(std::move(bytes));
}

}  // namespace

nlohmann::json resume_key(const TrainConfig& c) {
  nlohmann::json key = {{"data", c.data},
                        {"epochs", c.epochs},
                        {"batch_size", c.batch_size},
                        {"lr", c.lr},
                        {"weight_decay", c.weight_decay},
                        {"clip_norm", c.clip_norm},
                        {"schedule", c.schedule},
                        {"step_epochs", c.step_epochs},
                        {"step_gamma", c.step_gamma},
                        {"lr_min", c.lr_min},
                        {"patience", c.patience},
                        {"val_trajectories", c.val_trajectories},
                        {"seed", c.seed},
                        {"normalize", c.normalize},
                        {"max_epoch_fraction", c.max_epoch_fraction},
                        {"init_from", c.init_from}};
  // Only when not the default, so that the checkpoints of earlier Adam runs still resume.
  if (c.optimizer != "adam") key["optimizer"] = c.optimizer;
  return key;
}

nlohmann::json run_key(const TrainConfig& cfg, torch::nn::Module& module, int world_size) {
  nlohmann::json key = resume_key(cfg);
  std::ostringstream m;
  module.pretty_print(m);
  key["model"] = m.str();
  key["world_size"] = world_size;
  key["threads"] = torch::get_num_threads();
  return key;
}

void save_checkpoint(Run& r, const RunState& st) {
  if (!r.dist.is_root()) return;
  torch::serialize::OutputArchive archive, model_archive, opt_archive;
  r.task.module->save(model_archive);
  r.optimizer->save(opt_archive);
  archive.write("model", model_archive);
  archive.write("optimizer", opt_archive);
  archive.write("epoch", torch::tensor(static_cast<int64_t>(st.epochs_done)));
  archive.write("step", torch::tensor(st.step));
  archive.write("loss_sum", torch::tensor(st.loss_sum, torch::kFloat64));
  archive.write("seen", torch::tensor(st.seen));
  {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    archive.write("generator", gen.get_state());
  }
  archive.write("best_val", torch::tensor(st.best_val, torch::kFloat64));
  archive.write("best_epoch", torch::tensor(static_cast<int64_t>(st.best_epoch)));
  archive.write("bad_epochs", torch::tensor(static_cast<int64_t>(st.bad_epochs)));
  archive.write("metrics_csv", string_tensor(st.metrics_csv));
  archive.write("config", string_tensor(r.key.dump()));
  PendingFile checkpoint(r.dir / kCheckpoint);
  archive.save_to(checkpoint.write_path().string());
  checkpoint.commit();
}

RunState load_checkpoint(Run& r) {
  const auto ck = r.dir / kCheckpoint;
  const std::string bytes = checkpoint_bytes(r);
  torch::serialize::InputArchive archive;
  archive.load_from(bytes.data(), bytes.size());
  // A fresh tensor per key: read() into a defined tensor keeps its dtype.
  auto read = [&](const char* name) {
    torch::Tensor t;
    archive.read(name, t);
    return t;
  };
  const auto saved = nlohmann::json::parse(tensor_string(read("config")));
  std::string diff;
  for (const auto& [k, v] : r.key.items())
    // Keys newer than the checkpoint (the model, threads, init_from, world_size) pass when they
    // hold what older runs had: checkpoints written before them resume as before.
    if (!saved.contains(k) && (k == "model" || k == "threads" || (k == "init_from" && v == "") ||
                               (k == "world_size" && v == 1)))
      continue;
    else if (saved.value(k, nlohmann::json()) != v)
      diff += " " + k + " (checkpoint " + saved[k].dump() + ", now " + v.dump() + ")" +
              (k == "threads"
                   ? ": another thread count sums in another order and would not resume bit for "
                     "bit; pass --threads " +
                         saved[k].dump()
                   : "");
  if (!diff.empty())
    throw ConfigError(ck.string() +
                      ": resume needs the settings of the interrupted run; differs:" + diff);
  torch::serialize::InputArchive model_archive, opt_archive;
  archive.read("model", model_archive);
  archive.read("optimizer", opt_archive);
  r.task.module->load(model_archive);
  r.optimizer->load(opt_archive);
  RunState st;
  st.epochs_done = static_cast<int>(read("epoch").item<int64_t>());
  st.best_val = read("best_val").item<double>();
  st.best_epoch = static_cast<int>(read("best_epoch").item<int64_t>());
  st.bad_epochs = static_cast<int>(read("bad_epochs").item<int64_t>());
  st.metrics_csv = upgrade_metrics(tensor_string(read("metrics_csv")));
  torch::Tensor step;
  if (archive.try_read("step", step) && step.item<int64_t>() > 0) {
    // Saved by SIGINT/SIGTERM inside an epoch: continue at that step.
    st.step = step.item<int64_t>();
    st.loss_sum = read("loss_sum").item<double>();
    st.seen = read("seen").item<int64_t>();
    st.generator = read("generator");
  }
  spdlog::info("resumed {} at epoch {}{} (best validation loss {:.6g} at epoch {})", r.dir.string(),
               st.epochs_done + 1, st.step ? fmt::format(", step {}", st.step + 1) : "",
               st.best_val, st.best_epoch);
  return st;
}

}  // namespace dvlinit::train::detail
