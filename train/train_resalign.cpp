// train_resalign: trains ResAlignNet (alignment) on a pack from dvl_pack and exports the best
// model as TorchScript with metadata.json (PROTOCOL section 6).
#include <spdlog/spdlog.h>

#include "dvlinit/core/cli_config.hpp"
#include "dvlinit/core/tool.hpp"
#include "dvlinit/train/tasks.hpp"

using namespace dvlinit;

int main(int argc, char** argv) {
  CLI::App app{
      "train_resalign: train ResAlignNet (alignment) on packed windows; --resume continues an "
      "interrupted run; under torchrun, data-parallel over the ranks (Gloo)"};
  ConfigBinder binder(app);
  train::TrainConfig cfg;
  train::ArchConfig arch;
  train::bind_train_config(binder, cfg);
  train::bind_arch_config(binder, arch, "resalignnet");
  return run_tool(app, argc, argv, [&] {
    binder.apply();
    // Checked here, before the pack is read, so a message names the config line or flag.
    std::string why;
    if (!cfg.is_valid(&why)) throw binder.error(why);
    // Started by torchrun (or with RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT): data-parallel.
    const auto dist = train::join_from_environment(cfg.dist);
    spdlog::info("resolved options: {}", binder.resolved().dump());
    train::install_stop_handlers();
    const auto result = train::run_resalign_training(cfg, arch, dist.get());
    if (result.interrupted)
      throw Interrupted(train::stop_signal(),
                        "interrupted; the checkpoint is saved: continue with --resume " +
                            (cfg.resume.empty() ? cfg.out : cfg.resume));
    spdlog::info("done: {} epochs, best epoch {}, model {}", result.epochs_run, result.best_epoch,
                 result.model_file.string());
  });
}
