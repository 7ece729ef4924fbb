// train_resalign: trains ResAlignNet (alignment) on a pack from dvl_pack and exports the best
// model as TorchScript with metadata.json (PROTOCOL section 6).
#include "dvlinit/app/training.hpp"
#include "dvlinit/models/metadata.hpp"

int main(int argc, char** argv) {
  return dvlinit::run_training_tool(
      argc, argv,
      "train_resalign: train ResAlignNet (alignment) on packed windows; --resume continues an "
      "interrupted run; under torchrun, data-parallel over the ranks (Gloo)",
      dvlinit::models::kKindResAlignNet);
}
