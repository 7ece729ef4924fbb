// train_dcnet: trains DCNet (calibration) on a pack from dvl_pack and exports the best
// model as TorchScript with metadata.json (PROTOCOL section 6).
#include "dvlinit/models/metadata.hpp"
#include "dvlinit/train/training_tool.hpp"

int main(int argc, char** argv) {
  return dvlinit::train::run_training_tool(
      argc, argv,
      "train_dcnet: train DCNet (calibration) on packed windows; --resume continues an interrupted "
      "run; under torchrun, data-parallel over the ranks (Gloo)",
      dvlinit::models::kKindDCNet);
}
