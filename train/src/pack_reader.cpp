/// Reading a pack file: its digest checked without libhdf5 (pack_digest.hpp), or, without one, a
/// first read in a sandboxed child (pack_sandbox.hpp); then the file's bytes pre-checked
/// (h5_precheck.hpp), and every attribute and dataset of the schema (pack_schema.hpp) checked
/// for type and shape before it is read.
#include "dvlinit/train/pack_reader.hpp"

#include <H5Cpp.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "h5_precheck.hpp"
#include "pack_digest.hpp"
#include "pack_h5.hpp"
#include "pack_sandbox.hpp"

namespace fs = std::filesystem;

namespace dvlinit::train {

namespace {

namespace schema = pack_schema;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw DataError(file, 0, 0, what);
}

std::string type_name(const H5::DataType& t) {
  const H5T_class_t c = t.getClass();
  const std::string bits = std::to_string(t.getSize() * 8);
  switch (c) {
    case H5T_FLOAT:
      return "float" + bits;
    case H5T_INTEGER:
      return (H5Tget_sign(t.getId()) == H5T_SGN_NONE ? "uint" : "int") + bits;
    case H5T_STRING:
      return "string";
    case H5T_COMPOUND:
      return "compound";
    default:
      return "HDF5 type class " + std::to_string(static_cast<int>(c));
  }
}

std::string shape_name(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + "]";
}

/// True when every component of an absolute path exists.
bool path_exists(const H5::H5File& file, const std::string& path) {
  std::size_t pos = 0;
  while ((pos = path.find('/', pos + 1)) != std::string::npos)
    if (H5Lexists(file.getId(), path.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
  return H5Lexists(file.getId(), path.c_str(), H5P_DEFAULT) > 0;
}

/// Opens a dataset and checks its element type; returns its shape.
H5::DataSet open_checked(const H5::H5File& file, const std::string& fname,
                         const PackDataset& dataset, std::vector<hsize_t>* dims) {
  const std::string name = dataset.path;
  if (!path_exists(file, name))
    fail(fname, "dataset " + name + ": missing (expected a dvl_pack file, PROTOCOL section 6)");
  if (H5Oexists_by_name(file.getId(), name.c_str(), H5P_DEFAULT) <= 0)
    fail(fname, "dataset " + name + ": is a dangling link");
  H5O_info_t info;
  if (H5Oget_info_by_name(file.getId(), name.c_str(), &info, H5P_DEFAULT) < 0 ||
      info.type != H5O_TYPE_DATASET)
    fail(fname, name + ": expected a dataset, found a group or another object");
  H5::DataSet ds = file.openDataSet(name);
  const H5::DataType t = ds.getDataType();
  if (!detail::has_dtype(t, dataset.dtype))
    fail(fname, "dataset " + name + ": expected dtype " + dtype_name(dataset.dtype) + ", found " +
                    type_name(t));
  const H5::DataSpace space = ds.getSpace();
  if (!space.isSimple()) fail(fname, "dataset " + name + ": expected a simple dataspace");
  dims->assign(static_cast<std::size_t>(space.getSimpleExtentNdims()), 0);
  space.getSimpleExtentDims(dims->data());
  return ds;
}

/// A dataset of N windows of W samples, its shape checked against the schema's.
template <class T>
std::vector<T> read_dataset(const H5::H5File& file, const std::string& fname,
                            const PackDataset& dataset, hsize_t N, hsize_t W,
                            const std::string& dims_text) {
  const std::string name = dataset.path;
  const std::vector<hsize_t> expected_dims = detail::h5_shape(dataset, N, W);
  std::vector<hsize_t> dims;
  H5::DataSet ds = open_checked(file, fname, dataset, &dims);
  if (dims != expected_dims)
    fail(fname, "dataset " + name + ": expected shape " + shape_name(expected_dims) + " " +
                    dims_text + ", found " + shape_name(dims));
  std::size_t count = 1, bytes = 0;
  for (const hsize_t d : dims)
    if (__builtin_mul_overflow(count, static_cast<std::size_t>(d), &count))
      fail(fname,
           "dataset " + name + ": shape " + shape_name(dims) + " is too large to hold in memory");
  if (__builtin_mul_overflow(count, sizeof(T), &bytes))
    fail(fname,
         "dataset " + name + ": shape " + shape_name(dims) + " is too large to hold in memory");
  // The shape comes from the file: before allocating it, check that the file
  // stores that much (deflate packs at most about 1032:1, so more than 2048
  // bytes per stored byte is a damaged header, not compression).
  if (count > 0) {
    constexpr hsize_t kMaxRatio = 2048;
    const hsize_t stored = H5Dget_storage_size(ds.getId());
    if (stored == 0 || bytes / kMaxRatio > stored)
      fail(fname, "dataset " + name + ": shape " + shape_name(dims) + " is " +
                      std::to_string(bytes) + " bytes, but the file stores only " +
                      std::to_string(stored) + " bytes of it (damaged or incomplete?)");
  }
  std::vector<T> v(count);
  if (count > 0) ds.read(v.data(), detail::memory_type(dataset.dtype));
  return v;
}

H5::Attribute open_attr(const H5::H5File& file, const std::string& fname, const std::string& name,
                        H5T_class_t want, const std::string& want_text) {
  if (!file.attrExists(name))
    fail(fname, "attribute " + name + ": missing (expected " + want_text + ")");
  H5::Attribute a = file.openAttribute(name);
  const H5T_class_t c = a.getTypeClass();
  const bool numeric_ok = want == H5T_FLOAT && (c == H5T_FLOAT || c == H5T_INTEGER);
  if (c != want && !numeric_ok)
    fail(fname,
         "attribute " + name + ": expected " + want_text + ", found " + type_name(a.getDataType()));
  if (a.getSpace().getSimpleExtentNpoints() != 1)
    fail(fname, "attribute " + name + ": expected a scalar, found " +
                    std::to_string(a.getSpace().getSimpleExtentNpoints()) + " values");
  return a;
}

std::string read_str_attr(const H5::H5File& file, const std::string& fname,
                          const std::string& name) {
  H5::Attribute a = open_attr(file, fname, name, H5T_STRING, "a string");
  const H5::StrType type = a.getStrType();
  std::string s;
  if (type.isVariableStr()) {
    // Read through the C API: on a damaged file H5Aread can succeed with a NULL string, which
    // H5::Attribute::read passes to strlen (found by fuzz_pack).
    char* text = nullptr;
    if (H5Aread(a.getId(), type.getId(), &text) < 0 || text == nullptr)
      fail(fname, "attribute " + name + ": a variable-length string that cannot be read");
    s = text;
    H5free_memory(text);
  } else {
    a.read(type, s);
  }
  while (!s.empty() && s.back() == '\0') s.pop_back();  // fixed-length, null padded
  return s;
}

std::int64_t read_int_attr(const H5::H5File& file, const std::string& fname,
                           const std::string& name) {
  H5::Attribute a = open_attr(file, fname, name, H5T_INTEGER, "an integer");
  std::int64_t v = 0;
  a.read(H5::PredType::NATIVE_INT64, &v);
  return v;
}

double read_num_attr(const H5::H5File& file, const std::string& fname, const std::string& name) {
  H5::Attribute a = open_attr(file, fname, name, H5T_FLOAT, "a number");
  double v = 0;
  a.read(H5::PredType::NATIVE_DOUBLE, &v);
  return v;
}

PackData read_open(const H5::H5File& file, const std::string& f, const PackExpect& expect) {
  PackData p;
  p.protocol = read_str_attr(file, f, schema::kProtocolAttr);
  if (p.protocol != kPackProtocol)
    fail(f, std::string("attribute protocol: expected '") + kPackProtocol + "', found '" +
                p.protocol + "'");
  const std::int64_t window = read_int_attr(file, f, schema::kWindowAttr);
  p.rate_hz = read_num_attr(file, f, schema::kRateHzAttr);
  p.seed = read_int_attr(file, f, schema::kSeedAttr);
  p.source = read_str_attr(file, f, schema::kSourceAttr);
  const bool has_kind = file.attrExists(schema::kKindAttr);
  if (has_kind) p.kind = read_str_attr(file, f, schema::kKindAttr);
  if (!std::isfinite(p.rate_hz) || p.rate_hz <= 0.0)
    fail(f, "attribute rate_hz: expected a positive rate [Hz], found " + format_double(p.rate_hz));
  if (!expect.kind.empty() && p.kind != expect.kind)
    fail(f, "attribute kind: expected '" + expect.kind + "', found '" +
                (has_kind ? p.kind : std::string("(missing)")) + "'");

  std::vector<hsize_t> in_dims;
  open_checked(file, f, schema::kInputs, &in_dims);
  if (in_dims.size() != 3 || in_dims[1] != static_cast<hsize_t>(schema::kInputs.cols))
    fail(f, "dataset /inputs: expected shape [N, 6, W], found " + shape_name(in_dims));
  const hsize_t N = in_dims[0], W = in_dims[2];
  if (N == 0) fail(f, "dataset /inputs: expected at least one window, found N = 0");
  if (window != static_cast<std::int64_t>(W))
    fail(f, "attribute window: expected the /inputs window W = " + std::to_string(W) + ", found " +
                std::to_string(window));
  if (expect.window > 0 && static_cast<hsize_t>(expect.window) != W)
    fail(f, "dataset /inputs: expected a window of " + std::to_string(expect.window) +
                " samples, found " + std::to_string(W));
  p.window = static_cast<int>(W);
  p.n = static_cast<std::size_t>(N);
  const std::string nw = "(N = " + std::to_string(N) + ")";
  p.inputs = read_dataset<float>(file, f, schema::kInputs, N, W, nw);
  p.euler_deg = read_dataset<float>(file, f, schema::kEulerDeg, N, W, nw);
  p.scale = read_dataset<float>(file, f, schema::kScale, N, W, nw);
  p.bias_beam = read_dataset<float>(file, f, schema::kBiasBeam, N, W, nw);
  p.trajectory = read_dataset<std::int32_t>(file, f, schema::kTrajectory, N, W, nw);
  p.etc_index = read_dataset<std::int32_t>(file, f, schema::kEtcIndex, N, W, nw);
  p.start_index = read_dataset<std::int32_t>(file, f, schema::kStartIndex, N, W, nw);
  for (std::size_t i = 0; i < p.inputs.size(); ++i)
    if (!std::isfinite(p.inputs[i])) {
      const std::size_t w = i / (6 * W), c = i / W % 6, k = i % W;
      fail(f, "dataset /inputs: expected finite values, found " + format_double(p.inputs[i]) +
                  " at [" + std::to_string(w) + ", " + std::to_string(c) + ", " +
                  std::to_string(k) + "]");
    }
  return p;
}

/// What read_pack does with libhdf5: the pre-checks of the bytes, then the whole read.
PackData read_checked(const fs::path& path, const PackExpect& expect) {
  const std::string f = path.string();
  H5::Exception::dontPrint();
  const htri_t is_h5 = H5Fis_hdf5(f.c_str());
  if (is_h5 <= 0)
    fail(f, "pack file: expected an HDF5 file (written by dvl_pack), found " +
                std::string(is_h5 == 0 ? "another format" : "an unreadable file"));
  // Damage that libhdf5 1.10 hangs or overruns on is refused before it opens the file.
  if (const std::string bad = detail::damaged_global_heap(path); !bad.empty())
    fail(f, "pack file: damaged HDF5 file: " + bad);
  try {
    const H5::H5File file(f, H5F_ACC_RDONLY);
    return read_open(file, f, expect);
  } catch (const H5::Exception& e) {
    fail(f,
         "pack file: HDF5 cannot open or read it (corrupt or incomplete?): " + detail::describe(e));
  }
}

bool& verify_by_default() {
  static bool verify = true;
  return verify;
}

}  // namespace

void set_pack_verification(bool verify) { verify_by_default() = verify; }

namespace {

/// PackData as bytes (the sandbox's child to the parent, same binary, same machine): its fields
/// in the order of pack_fields, a vector or a string as its length then its elements.
class ByteWriter {
 public:
  template <class T>
  void operator()(const T& v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T>
  void operator()(const std::vector<T>& v) {
    (*this)(static_cast<std::uint64_t>(v.size()));
    out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void operator()(const std::string& s) {
    (*this)(static_cast<std::uint64_t>(s.size()));
    out_ += s;
  }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

class ByteReader {
 public:
  ByteReader(const std::string& bytes, const std::string& file) : b_(bytes), file_(file) {}
  template <class T>
  void operator()(T& v) {
    need(sizeof v);
    std::memcpy(&v, b_.data() + at_, sizeof v);
    at_ += sizeof v;
  }
  template <class T>
  void operator()(std::vector<T>& v) {
    std::uint64_t n = 0;
    (*this)(n);
    if (n > (b_.size() - at_) / sizeof(T)) short_read();
    v.resize(n);
    std::memcpy(v.data(), b_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
  }
  void operator()(std::string& s) {
    std::uint64_t n = 0;
    (*this)(n);
    need(n);
    s.assign(b_.data() + at_, n);
    at_ += n;
  }
  void done() const {
    if (at_ != b_.size()) short_read();
  }

 private:
  void need(std::uint64_t n) const {
    if (n > b_.size() - at_) short_read();
  }
  [[noreturn]] void short_read() const {
    fail(file_, "pack file: the sandboxed read handed over " + std::to_string(b_.size()) +
                    " bytes that are not a whole pack (the child was cut short?)");
  }
  const std::string& b_;
  const std::string& file_;
  std::size_t at_ = 0;
};

/// Every field of a PackData, in one order, for the writer and the reader alike.
template <class Pack, class Io>
void pack_fields(Pack& p, Io& io) {
  io(p.window);
  io(p.rate_hz);
  io(p.kind);
  io(p.protocol);
  io(p.source);
  io(p.seed);
  io(p.inputs);
  io(p.euler_deg);
  io(p.scale);
  io(p.bias_beam);
  io(p.trajectory);
  io(p.etc_index);
  io(p.start_index);
  io(p.n);
}

std::string pack_data_bytes(const PackData& p) {
  ByteWriter w;
  pack_fields(p, w);
  return w.take();
}

PackData unpack_data(const std::string& bytes, const std::string& file) {
  ByteReader r(bytes, file);
  PackData p;
  pack_fields(p, r);
  r.done();
  return p;
}

}  // namespace

PackData read_pack(const fs::path& path, const PackExpect& expect) {
  const std::string f = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec))
    fail(f, "pack file: no such file (expected an HDF5 file written by dvl_pack)");
  if (!fs::is_regular_file(path, ec)) fail(f, "pack file: not a regular file");
  if (!expect.verify.value_or(verify_by_default())) {
    spdlog::warn(
        "{}: --no-verify: the pack's digest is not checked and libhdf5 reads it without the "
        "sandbox (a damaged file can crash this process)",
        f);
    return read_checked(path, expect);
  }
  // The digest is checked by plain C++ before libhdf5 sees a byte; a file without one (h5py,
  // an older dvl_pack) is read first in a child process, whose crash is only an error here.
  // (The child does the whole read and hands over the data: libhdf5 never reads such a file in
  // this process, so a damaged one's over-read, which need not crash, stays in the child.)
  if (detail::check_pack_digest(path) == detail::PackDigest::absent) {
    spdlog::info(
        "{}: no digest (written by h5py, or by an older dvl_pack): read in a sandboxed child "
        "process first; scripts/seal_pack.py adds one",
        f);
    // 2 GiB over the tool's own address space, plus room for the datasets of a large pack and
    // their copy for the pipe.
    detail::SandboxLimits limits;
    if (const std::uintmax_t size = fs::file_size(path, ec); !ec) limits.memory_bytes += 16 * size;
    return unpack_data(detail::run_sandboxed(
                           f, [&] { return pack_data_bytes(read_checked(path, expect)); }, limits),
                       f);
  }
  return read_checked(path, expect);
}

}  // namespace dvlinit::train
