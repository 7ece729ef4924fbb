#include "pack_h5.hpp"

namespace dvlinit::train::detail {

namespace {

/// Innermost-first descriptions of the current HDF5 error stack ("" when empty).
std::string hdf5_error_stack() {
  std::string out;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* err, void* data) -> herr_t {
        auto* s = static_cast<std::string*>(data);
        if (n < 3 && err->desc && *err->desc)
          *s += (s->empty() ? "" : "; ") + std::string(err->desc);
        return 0;
      },
      &out);
  return out;
}

}  // namespace

const H5::PredType& file_type(PackDtype dtype) {
  return dtype == PackDtype::f32 ? H5::PredType::IEEE_F32LE : H5::PredType::STD_I32LE;
}

const H5::PredType& memory_type(PackDtype dtype) {
  return dtype == PackDtype::f32 ? H5::PredType::NATIVE_FLOAT : H5::PredType::NATIVE_INT32;
}

bool has_dtype(const H5::DataType& type, PackDtype dtype) {
  return dtype == PackDtype::f32 ? (type.getClass() == H5T_FLOAT && type.getSize() == 4)
                                 : (type.getClass() == H5T_INTEGER && type.getSize() == 4 &&
                                    H5Tget_sign(type.getId()) == H5T_SGN_2);
}

std::vector<hsize_t> h5_shape(const PackDataset& dataset, hsize_t rows, hsize_t window) {
  const std::vector<std::uint64_t> dims = pack_shape(dataset, rows, window);
  return {dims.begin(), dims.end()};
}

std::string describe(const H5::Exception& e) {
  std::string msg = e.getFuncName() + ": " + e.getDetailMsg();
  const std::string stack = hdf5_error_stack();
  if (!stack.empty()) msg += " (" + stack + ")";
  return msg;
}

}  // namespace dvlinit::train::detail
