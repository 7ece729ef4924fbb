#include "dvlinit/train/pack_schema.hpp"

namespace dvlinit::train {

bool is_pack_kind(const std::string& kind) { return kind == kPackResAlign || kind == kPackDCNet; }

std::vector<std::uint64_t> pack_shape(const PackDataset& dataset, std::uint64_t rows,
                                      std::uint64_t window) {
  std::vector<std::uint64_t> dims{rows};
  if (dataset.cols > 0) dims.push_back(static_cast<std::uint64_t>(dataset.cols));
  if (dataset.windowed) dims.push_back(window);
  return dims;
}

const char* dtype_name(PackDtype dtype) { return dtype == PackDtype::f32 ? "float32" : "int32"; }

}  // namespace dvlinit::train
