/// Window packing and the validating reader (PROTOCOL section 6). Data flows:
/// config -> every trajectory read and checked -> ETC draws (one sampler) ->
/// per draw: apply_etc over the whole trajectory -> windows -> row buffers that
/// write whole chunks -> temp HDF5 file -> fsync + rename onto the target.
#include "dvlinit/train/pack.hpp"

#include <H5Cpp.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <stdexcept>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/progress.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "h5_precheck.hpp"

namespace fs = std::filesystem;

namespace dvlinit::train {

namespace {

constexpr hsize_t kChunkRows = 256;  ///< windows per HDF5 chunk
constexpr int kDeflateLevel = 4;

std::string join_ids(const std::vector<int>& ids) {
  std::string s;
  for (const int id : ids) s += (s.empty() ? "" : ",") + std::to_string(id);
  return s;
}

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

std::string describe(const H5::Exception& e) {
  std::string msg = e.getFuncName() + ": " + e.getDetailMsg();
  const std::string stack = hdf5_error_stack();
  if (!stack.empty()) msg += " (" + stack + ")";
  return msg;
}

// ---- writing -----------------------------------------------------------

/// A chunked, shuffled and deflated dataset of shape dims (dims[0] = rows).
H5::DataSet create_dataset(H5::H5File& file, const std::string& name, const H5::PredType& type,
                           const std::vector<hsize_t>& dims) {
  std::vector<hsize_t> chunk = dims;
  chunk[0] = std::max<hsize_t>(1, std::min(dims[0], kChunkRows));
  H5::DSetCreatPropList plist;
  H5Pset_obj_track_times(plist.getId(),
                         0);  // no creation times: the same inputs give the same bytes
  plist.setChunk(static_cast<int>(chunk.size()), chunk.data());
  if (H5Zfilter_avail(H5Z_FILTER_SHUFFLE) > 0) plist.setShuffle();
  if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) plist.setDeflate(kDeflateLevel);
  H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
  return file.createDataSet(name, type, space, plist);
}

/// A group without creation times (HDF5 records them by default), as the datasets.
void create_group(H5::H5File& file, const char* name) {
  const hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(gcpl, 0);
  const hid_t g = H5Gcreate2(file.getId(), name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
  H5Pclose(gcpl);
  if (g < 0) throw H5::GroupIException("create_group", std::string("cannot create ") + name);
  H5Gclose(g);
}

/// Appends rows to a dataset, writing whole chunks so that no compressed chunk
/// is ever read back and rewritten.
template <class T>
class RowWriter {
 public:
  RowWriter(H5::H5File& file, const std::string& name, const H5::PredType& file_type,
            const H5::PredType& mem_type, std::vector<hsize_t> dims)
      : dims_(std::move(dims)), mem_type_(mem_type) {
    row_size_ = 1;
    for (std::size_t i = 1; i < dims_.size(); ++i) row_size_ *= dims_[i];
    ds_ = create_dataset(file, name, file_type, dims_);
  }
  void append(const T* rows, std::size_t n_rows) {
    buf_.insert(buf_.end(), rows, rows + n_rows * row_size_);
    const std::size_t buffered = buf_.size() / row_size_;
    if (buffered >= kChunkRows) write(buffered - buffered % kChunkRows);
  }
  void finish() {
    if (!buf_.empty()) write(buf_.size() / row_size_);
    if (written_ != dims_[0])
      throw std::logic_error("pack: wrote " + std::to_string(written_) + " rows of " +
                             std::to_string(dims_[0]));
  }

 private:
  void write(std::size_t n_rows) {
    H5::DataSpace fspace = ds_.getSpace();
    std::vector<hsize_t> start(dims_.size(), 0), count = dims_;
    start[0] = written_;
    count[0] = n_rows;
    fspace.selectHyperslab(H5S_SELECT_SET, count.data(), start.data());
    H5::DataSpace mspace(static_cast<int>(count.size()), count.data());
    ds_.write(buf_.data(), mem_type_, mspace, fspace);
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(n_rows * row_size_));
    written_ += n_rows;
  }
  std::vector<hsize_t> dims_;
  H5::PredType mem_type_;
  H5::DataSet ds_;
  std::size_t row_size_ = 1;
  std::vector<T> buf_;
  hsize_t written_ = 0;
};

void write_attr(H5::H5File& f, const std::string& name, const std::string& value) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  H5::Attribute a = f.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  a.write(type, value);
}
void write_attr(H5::H5File& f, const std::string& name, double value) {
  H5::Attribute a = f.createAttribute(name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_DOUBLE, &value);
}
void write_attr(H5::H5File& f, const std::string& name, std::int64_t value) {
  H5::Attribute a = f.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_INT64, &value);
}
void write_attr_i32(H5::H5File& f, const std::string& name, std::int32_t value) {
  H5::Attribute a = f.createAttribute(name, H5::PredType::STD_I32LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_INT32, &value);
}

struct Layout {
  int window = 0, stride = 0;
  double rate_hz = 0.0;
  std::vector<std::size_t> windows_per_traj;  ///< per trajectory (not per draw)
  std::vector<int> draws_per_traj;            ///< ETC draws of each trajectory
  std::size_t n_windows = 0;
};

/// Draws of a trajectory by its pack id: the fleet's own count, else the data folders'.
int draws_of(const PackConfig& cfg, int pack_id) {
  const bool fleet = pack_id > PackConfig::kFleetIdOffset && !cfg.fleet.empty();
  return fleet && cfg.fleet_draws_per_trajectory > 0 ? cfg.fleet_draws_per_trajectory
                                                     : cfg.draws_per_trajectory;
}

/// (folder, id in the folder, id in the pack) of every trajectory packed, in pack order.
struct SourceTrajectory {
  std::string dir;
  int id = 0, pack_id = 0;
};
std::vector<SourceTrajectory> source_trajectories(const PackConfig& cfg) {
  std::vector<SourceTrajectory> out;
  for (const auto& dir : cfg.data_dirs)
    for (const int id : cfg.trajectories) out.push_back({dir, id, id});
  if (!cfg.fleet.empty()) {
    const std::vector<int> ids = cfg.fleet_trajectories.empty() ? logs::list_trajectories(cfg.fleet)
                                                                : cfg.fleet_trajectories;
    if (ids.empty())
      throw ConfigError("fleet: " + cfg.fleet +
                        " holds no TrajectoryN folder (expected dvl_simulate --fleet)");
    for (const int id : ids) out.push_back({cfg.fleet, id, PackConfig::kFleetIdOffset + id});
  }
  return out;
}

std::size_t window_count(std::size_t samples, int window, int stride) {
  if (samples < static_cast<std::size_t>(window)) return 0;
  return (samples - static_cast<std::size_t>(window)) / static_cast<std::size_t>(stride) + 1;
}

Layout plan(const PackConfig& cfg, const std::vector<Trajectory>& trajs) {
  Layout l;
  l.rate_hz = trajs.front().rate_hz;
  for (const Trajectory& t : trajs)
    if (std::abs(t.rate_hz - l.rate_hz) > 1e-6 * l.rate_hz)
      throw DataError(t.source, 0, 0,
                      "a sample rate of " + format_double(l.rate_hz) + " Hz (that of " +
                          trajs.front().source + ", one file has one window length), found " +
                          format_double(t.rate_hz) + " Hz");
  l.window = static_cast<int>(std::lround(cfg.window_s * l.rate_hz));
  l.stride = static_cast<int>(std::lround(cfg.stride_s * l.rate_hz));
  if (l.window < 2)
    throw ConfigError("window_s = " + format_double(cfg.window_s) + " s at " +
                      format_double(l.rate_hz) + " Hz is " + std::to_string(l.window) +
                      " samples; expected at least 2");
  if (l.stride < 1)
    throw ConfigError("stride_s = " + format_double(cfg.stride_s) + " s at " +
                      format_double(l.rate_hz) + " Hz is less than one sample");
  for (const Trajectory& t : trajs) {
    // With stagger, the windows of a draw start up to stride - 1 samples late.
    const std::size_t late = cfg.stagger ? static_cast<std::size_t>(l.stride - 1) : 0;
    const std::size_t n = t.size() > late ? window_count(t.size() - late, l.window, l.stride) : 0;
    if (n == 0)
      spdlog::warn("{}: {} samples, shorter than one window of {}; skipped", t.source, t.size(),
                   l.window);
    l.windows_per_traj.push_back(n);
    l.draws_per_traj.push_back(draws_of(cfg, t.id));
    l.n_windows += n * static_cast<std::size_t>(l.draws_per_traj.back());
  }
  if (l.n_windows == 0)
    throw ConfigError("no trajectory has a full window of " + std::to_string(l.window) +
                      " samples; nothing to pack");
  if (l.n_windows > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw ConfigError("too many windows (" + std::to_string(l.n_windows) + ") for one file");
  return l;
}

const H5::PredType& kF32 = H5::PredType::IEEE_F32LE;
const H5::PredType& kI32 = H5::PredType::STD_I32LE;
const H5::PredType& kMemF = H5::PredType::NATIVE_FLOAT;
const H5::PredType& kMemI = H5::PredType::NATIVE_INT32;

/// The windows of one (trajectory, ETC draw), row-major as the datasets of the file.
struct DrawWindows {
  std::size_t n = 0;
  std::vector<float> inputs;                       ///< n * 6 * W
  std::vector<float> euler, scale, bias, perturb;  ///< n * 3, n * 3, n * 4, n * 3
  std::vector<std::int32_t> trajectory, etc_index, start_index;
};

/// The noised windows of one draw and their targets (PROTOCOL section 6). For DCNet the DVL
/// channels are aligned by `align_model` per window, or else by the truth perturbed by a seeded
/// rotation, as ResAlignNet would leave them.
DrawWindows draw_windows(const PackConfig& cfg, noise::BaseVelocity base,
                         const AlignModel& align_model, const Trajectory& traj,
                         const noise::Etc& etc, std::size_t d, int j, std::size_t n_win,
                         const Layout& l) {
  const auto W = static_cast<std::size_t>(l.window);
  const bool dcnet = cfg.kind == kPackDCNet;
  const std::uint64_t seed = noise::derive_seed(static_cast<std::uint64_t>(cfg.seed), etc.name,
                                                traj.id, noise::Role::train);
  const noise::NoisedInputs noised = noise::apply_etc(traj, etc, seed, base);
  const std::size_t first = cfg.stagger ? static_cast<std::size_t>(j % l.stride) : 0;
  auto start = [&](std::size_t w) { return first + w * static_cast<std::size_t>(l.stride); };
  Series3 dvl = noised.v_d_meas;
  Vec3 r_deg = Vec3::Zero();
  std::vector<Vec3> window_r_deg;  // per window, when a model aligns each window
  if (dcnet && align_model) {
    for (std::size_t w = 0; w < n_win; ++w) {
      const auto s0 = static_cast<Eigen::Index>(start(w));
      const auto n = static_cast<Eigen::Index>(W);
      const Mat3 T_hat =
          align_model(noised.v_b_ref.middleRows(s0, n), noised.v_d_meas.middleRows(s0, n));
      // Windows overlap: each keeps its own aligned copy in the buffer below.
      window_r_deg.push_back(log_so3(etc.T_d_to_b().transpose() * T_hat) * kRadToDeg);
    }
  } else if (dcnet) {
    // u = T_hat v_d_meas with a slightly wrong alignment, as ResAlignNet would give.
    r_deg = align_perturbation_deg(static_cast<std::uint64_t>(cfg.seed), etc.name, traj.id,
                                   cfg.align_perturb_deg);
    const Mat3 T_hat = etc.T_d_to_b() * exp_so3(r_deg * kDegToRad);
    dvl = noised.v_d_meas * T_hat.transpose();
  }
  DrawWindows out;
  out.n = n_win;
  out.inputs.resize(n_win * 6 * W);
  for (std::size_t w = 0; w < n_win; ++w)
    for (int c = 0; c < 3; ++c)
      for (std::size_t k = 0; k < W; ++k) {
        const auto row = static_cast<Eigen::Index>(start(w) + k);
        out.inputs[(w * 6 + c) * W + k] = static_cast<float>(noised.v_b_ref(row, c));
        out.inputs[(w * 6 + 3 + c) * W + k] = static_cast<float>(
            window_r_deg.empty() ? dvl(row, c)
                                 : (etc.T_d_to_b() * exp_so3(window_r_deg[w] * kDegToRad) *
                                    noised.v_d_meas.row(row).transpose())[c]);
      }
  out.euler.resize(n_win * 3);
  out.scale.resize(n_win * 3);
  out.bias.resize(n_win * 4);
  out.perturb.resize(n_win * 3);
  out.trajectory.assign(n_win, traj.id);
  out.etc_index.assign(n_win, static_cast<std::int32_t>(d));
  out.start_index.resize(n_win);
  for (std::size_t w = 0; w < n_win; ++w) {
    for (int a = 0; a < 3; ++a) {
      out.euler[w * 3 + a] = static_cast<float>(etc.euler_deg[a]);
      out.scale[w * 3 + a] = static_cast<float>(etc.scale_pct[a] / 100.0);
      out.perturb[w * 3 + a] =
          static_cast<float>(window_r_deg.empty() ? r_deg[a] : window_r_deg[w][a]);
    }
    for (int a = 0; a < 4; ++a) out.bias[w * 4 + a] = static_cast<float>(etc.bias_beam[a]);
    out.start_index[w] = static_cast<std::int32_t>(start(w));
  }
  return out;
}

/// The window datasets of a pack, appended draw by draw.
class WindowTable {
 public:
  WindowTable(H5::H5File& file, hsize_t N, hsize_t W, bool dcnet)
      : inputs_(file, "/inputs", kF32, kMemF, {N, 6, W}),
        euler_(file, "/targets/euler_deg", kF32, kMemF, {N, 3}),
        scale_(file, "/targets/scale", kF32, kMemF, {N, 3}),
        bias_(file, "/targets/bias_beam", kF32, kMemF, {N, 4}),
        trajectory_(file, "/meta/trajectory", kI32, kMemI, {N}),
        etc_index_(file, "/meta/etc_index", kI32, kMemI, {N}),
        start_index_(file, "/meta/start_index", kI32, kMemI, {N}) {
    if (dcnet)
      perturb_ = std::make_unique<RowWriter<float>>(file, "/meta/align_perturb_deg", kF32, kMemF,
                                                    std::vector<hsize_t>{N, 3});
  }
  void append(const DrawWindows& w) {
    inputs_.append(w.inputs.data(), w.n);
    euler_.append(w.euler.data(), w.n);
    scale_.append(w.scale.data(), w.n);
    bias_.append(w.bias.data(), w.n);
    trajectory_.append(w.trajectory.data(), w.n);
    etc_index_.append(w.etc_index.data(), w.n);
    start_index_.append(w.start_index.data(), w.n);
    if (perturb_) perturb_->append(w.perturb.data(), w.n);
  }
  void finish() {
    inputs_.finish();
    euler_.finish();
    scale_.finish();
    bias_.finish();
    trajectory_.finish();
    etc_index_.finish();
    start_index_.finish();
    if (perturb_) perturb_->finish();
  }

 private:
  RowWriter<float> inputs_, euler_, scale_, bias_;
  RowWriter<std::int32_t> trajectory_, etc_index_, start_index_;
  std::unique_ptr<RowWriter<float>> perturb_;
};

/// /etc_table: every ETC draw, in draw order (row d of /meta/etc_index).
void write_etc_table(H5::H5File& file, const std::vector<noise::Etc>& draws) {
  const auto D = static_cast<hsize_t>(draws.size());
  std::vector<float> euler, scale, bias, dvl_std, gnss_std;
  for (const noise::Etc& etc : draws) {
    for (int a = 0; a < 3; ++a) euler.push_back(static_cast<float>(etc.euler_deg[a]));
    for (int a = 0; a < 3; ++a) scale.push_back(static_cast<float>(etc.scale_pct[a]));
    for (int a = 0; a < 4; ++a) bias.push_back(static_cast<float>(etc.bias_beam[a]));
    dvl_std.push_back(static_cast<float>(etc.dvl_std));
    gnss_std.push_back(static_cast<float>(etc.gnss_std));
  }
  auto table = [&](const std::string& name, const std::vector<float>& v, hsize_t cols) {
    std::vector<hsize_t> dims{D};
    if (cols > 1) dims.push_back(cols);
    RowWriter<float> w(file, "/etc_table/" + name, kF32, kMemF, dims);
    w.append(v.data(), D);
    w.finish();
  };
  table("euler_deg", euler, 3);
  table("scale_pct", scale, 3);
  table("bias_beam", bias, 4);
  table("dvl_std", dvl_std, 1);
  table("gnss_std", gnss_std, 1);
}

void write_pack_attributes(H5::H5File& file, const PackConfig& cfg, const Layout& l,
                           std::size_t n_draws) {
  std::string source = "data: ";
  for (std::size_t i = 0; i < cfg.data_dirs.size(); ++i)
    source += (i ? ", " : "") + cfg.data_dirs[i];
  source += "; trajectories: " + join_ids(cfg.trajectories);
  if (!cfg.fleet.empty())
    source += "; fleet: " + cfg.fleet + " (trajectory " +
              std::to_string(PackConfig::kFleetIdOffset) + " + vehicle)";
  write_attr(file, "protocol", std::string(kPackProtocol));
  write_attr(file, "kind", cfg.kind);
  write_attr_i32(file, "window", l.window);
  write_attr_i32(file, "stride", l.stride);
  write_attr(file, "window_s", cfg.window_s);
  write_attr(file, "stride_s", cfg.stride_s);
  write_attr(file, "rate_hz", l.rate_hz);
  write_attr(file, "seed", cfg.seed);
  write_attr(file, "base", cfg.base);
  write_attr(file, "source", source);
  write_attr(file, "config", config_json(cfg));
  write_attr(file, "n_windows", static_cast<std::int64_t>(l.n_windows));
  write_attr(file, "n_draws", static_cast<std::int64_t>(n_draws));
  write_attr_i32(file, "draws_per_trajectory", cfg.draws_per_trajectory);
  write_attr(file, "channels", std::string("ref_x,ref_y,ref_z,dvl_x,dvl_y,dvl_z"));
}

/// The bytes of an in-memory (core driver) HDF5 file.
std::vector<char> file_image(H5::H5File& file, const std::filesystem::path& target) {
  file.flush(H5F_SCOPE_GLOBAL);
  const ssize_t size = H5Fget_file_image(file.getId(), nullptr, 0);
  if (size < 0) throw std::runtime_error(target.string() + ": HDF5 could not give the file image");
  std::vector<char> image(static_cast<std::size_t>(size));
  if (H5Fget_file_image(file.getId(), image.data(), image.size()) != size)
    throw std::runtime_error(target.string() + ": HDF5 could not give the file image");
  return image;
}

void write_pack_file(const PendingFile& out, const PackConfig& cfg, const AlignModel& align_model,
                     const std::vector<Trajectory>& trajs, const std::vector<noise::Etc>& draws,
                     const Layout& l) {
  // The file is built in memory (HDF5's core driver) and its image written to the
  // pending output in one go: HDF5 cannot open the unnamed file by its
  // /proc/self/fd path, and packs (a few MB at the public split) fit in memory.
  H5::FileAccPropList fapl;
  fapl.setCore(std::size_t{16} << 20, false);
  H5::H5File file(out.target().filename().string(), H5F_ACC_TRUNC, H5::FileCreatPropList::DEFAULT,
                  fapl);
  create_group(file, "/targets");
  create_group(file, "/meta");
  create_group(file, "/etc_table");
  WindowTable windows(file, static_cast<hsize_t>(l.n_windows), static_cast<hsize_t>(l.window),
                      cfg.kind == kPackDCNet);
  const noise::BaseVelocity base = noise::parse_base_velocity(cfg.base, "base");
  Progress progress("pack", draws.size(), "draw");
  std::size_t d = 0;
  for (std::size_t ti = 0; ti < trajs.size(); ++ti)
    for (int j = 0; j < l.draws_per_traj[ti]; ++j, ++d) {
      if (l.windows_per_traj[ti] > 0)
        windows.append(draw_windows(cfg, base, align_model, trajs[ti], draws[d], d, j,
                                    l.windows_per_traj[ti], l));
      progress.tick(1, draws[d].name);
    }
  windows.finish();
  progress.finish();
  write_etc_table(file, draws);
  write_pack_attributes(file, cfg, l, draws.size());
  const std::vector<char> image = file_image(file, out.target());
  file.close();
  write_pending(out, [&](std::ostream& o) {
    o.write(image.data(), static_cast<std::streamsize>(image.size()));
  });
}

}  // namespace

// ---- config ------------------------------------------------------------

Validity PackConfig::check() const {
  if (data_dirs.empty())
    return InvalidValue{"data", "no data folder given (expected at least one)"};
  for (const auto& d : data_dirs)
    if (d.empty()) return InvalidValue{"data", "an empty folder name"};
  if (trajectories.empty()) return InvalidValue{"trajectories", "empty list"};
  std::set<int> seen;
  for (const int id : trajectories) {
    if (id < 1) return InvalidValue{"trajectories", "ids start at 1, got " + std::to_string(id)};
    if (!seen.insert(id).second)
      return InvalidValue{"trajectories", std::to_string(id) + " is listed twice"};
  }
  if (kind != kPackResAlign && kind != kPackDCNet)
    return InvalidValue{"kind", std::string("expected ") + kPackResAlign + " or " + kPackDCNet +
                                    ", got '" + kind + "'"};
  if (!noise::base_velocity_of(base))
    return InvalidValue{"base", noise::base_velocity_expected(base)};
  if (!std::isfinite(window_s) || window_s <= 0.0)
    return InvalidValue{"window_s",
                        "expected a positive number of seconds, got " + format_double(window_s)};
  if (!std::isfinite(stride_s) || stride_s <= 0.0)
    return InvalidValue{"stride_s",
                        "expected a positive number of seconds, got " + format_double(stride_s)};
  if (draws_per_trajectory < 1)
    return InvalidValue{"draws_per_trajectory",
                        "expected >= 1, got " + std::to_string(draws_per_trajectory)};
  if (fleet_draws_per_trajectory < 0)
    return InvalidValue{"fleet_draws_per_trajectory",
                        "expected >= 0 (0: draws_per_trajectory), got " +
                            std::to_string(fleet_draws_per_trajectory)};
  for (const int id : fleet_trajectories)
    if (id < 1 || id >= kFleetIdOffset)
      return InvalidValue{"fleet_trajectories", "expected vehicle ids in [1, " +
                                                    std::to_string(kFleetIdOffset - 1) + "], got " +
                                                    std::to_string(id)};
  if (!fleet_trajectories.empty() && fleet.empty())
    return InvalidValue{"fleet_trajectories", "given without a fleet folder (fleet)"};
  if (seed < 0)
    return InvalidValue{"seed", "expected an integer >= 0, got " + std::to_string(seed)};
  if (!std::isfinite(align_perturb_deg) || align_perturb_deg < 0.0)
    return InvalidValue{"align_perturb_deg",
                        "expected a finite STD >= 0 deg, got " + format_double(align_perturb_deg)};
  if (Validity r = ranges.check()) return r;
  if (!allow_eval_trajectories) {
    std::vector<int> bad;
    for (const int id : trajectories)
      if (std::find(forbid_ids.begin(), forbid_ids.end(), id) != forbid_ids.end())
        bad.push_back(id);
    if (!bad.empty())
      return InvalidValue{
          "trajectories",
          join_ids(bad) + (bad.size() == 1 ? " is" : " are") +
              " in the calibration/evaluation split (forbidden: " + join_ids(forbid_ids) +
              "); training on them leaks the evaluation. Pass --allow-eval-trajectories "
              "to pack them anyway"};
  }
  return std::nullopt;
}

std::string config_json(const PackConfig& cfg) {
  nlohmann::json j;
  j["data"] = cfg.data_dirs;
  j["trajectories"] = cfg.trajectories;
  j["kind"] = cfg.kind;
  j["window_s"] = cfg.window_s;
  j["stride_s"] = cfg.stride_s;
  j["draws_per_trajectory"] = cfg.draws_per_trajectory;
  j["stagger"] = cfg.stagger;
  j["etc_ranges"] = {
      {"euler_deg", cfg.ranges.euler_deg}, {"scale_pct", cfg.ranges.scale_pct},
      {"bias_beam", cfg.ranges.bias_beam}, {"dvl_std", cfg.ranges.dvl_std},
      {"gnss_std", cfg.ranges.gnss_std},   {"exclusion_deg", cfg.ranges.exclusion_deg}};
  j["exclude_etcs"] = cfg.exclude_etcs;
  j["seed"] = cfg.seed;
  j["base"] = cfg.base;
  j["debias_recorded_dvl"] = cfg.debias_recorded_dvl;
  j["install"] = cfg.install;
  j["fleet"] = cfg.fleet;
  j["fleet_trajectories"] = cfg.fleet_trajectories;
  j["fleet_draws_per_trajectory"] = cfg.fleet_draws_per_trajectory;
  j["align_perturb_deg"] = cfg.align_perturb_deg;
  j["forbid_ids"] = cfg.forbid_ids;
  j["allow_eval_trajectories"] = cfg.allow_eval_trajectories;
  return j.dump();
}

std::vector<noise::Etc> pack_draws(const PackConfig& cfg, std::size_t* rejected) {
  std::vector<noise::Etc> excluded;
  if (!cfg.exclude_etcs.empty()) excluded = noise::load_etc_table(cfg.exclude_etcs);
  noise::EtcSampler sampler(cfg.ranges, excluded, static_cast<std::uint64_t>(cfg.seed));
  std::vector<noise::Etc> draws;
  for (const SourceTrajectory& t : source_trajectories(cfg))
    for (int j = 0; j < draws_of(cfg, t.pack_id); ++j)
      draws.push_back(
          sampler.draw("train" + std::to_string(t.pack_id) + "_" + std::to_string(draws.size())));
  if (rejected) *rejected = sampler.rejected();
  return draws;
}

Vec3 align_perturbation_deg(std::uint64_t seed, const std::string& etc_name, int trajectory_id,
                            double std_deg) {
  std::mt19937_64 rng(
      noise::derive_seed(seed, "align/" + etc_name, trajectory_id, noise::Role::train));
  std::normal_distribution<double> n01(0.0, 1.0);
  Vec3 r;
  for (int a = 0; a < 3; ++a) r[a] = std_deg * n01(rng);
  return r;
}

PackSummary pack_windows(const PackConfig& cfg, const fs::path& out,
                         const AlignModel& align_model) {
  if (const Validity bad = cfg.check()) throw ConfigError("pack config: " + bad->message());
  if (out.empty()) throw ConfigError("out: no output file given");
  const auto t0 = std::chrono::steady_clock::now();
  H5::Exception::dontPrint();

  // Everything that can fail on the inputs fails here, before a byte is written.
  std::optional<pipeline::InstallTerms> install;
  if (!cfg.install.empty()) install = pipeline::load_install(cfg.install);
  std::vector<Trajectory> trajs;
  for (const SourceTrajectory& src : source_trajectories(cfg)) {
    Trajectory t = logs::read_akit(src.dir, src.id);
    t.id = src.pack_id;
    // The installation terms and the debiasing describe the recorded data, not the simulated fleet.
    const bool recorded = src.pack_id < PackConfig::kFleetIdOffset;
    if (install && recorded) t.v_b_dvl = pipeline::recorded_dvl_without_install(t, *install);
    if (cfg.debias_recorded_dvl && recorded) {
      // The recorded DVL sits a fixed rotation away from the GT (0.6-1.6 deg in
      // yaw on A-KIT), which the ETC labels do not know: remove it (Wahba over
      // the whole training trajectory) so the network learns the ETC geometry
      // and not the training trajectories' own mounting offset.
      const Mat3 R_dvl_to_gt = project_to_so3(t.v_b_gt.transpose() * t.v_b_dvl);
      t.v_b_dvl = t.v_b_dvl * R_dvl_to_gt.transpose();
    }
    trajs.push_back(std::move(t));
  }
  const Layout layout = plan(cfg, trajs);
  PackSummary sum;
  const std::vector<noise::Etc> draws = pack_draws(cfg, &sum.rejected);
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  ensure_writable_dir(parent);

  // A failure or a kill before commit() leaves no file at all.
  PendingFile file(out);
  try {
    write_pack_file(file, cfg, align_model, trajs, draws, layout);
  } catch (const H5::Exception& e) {
    throw std::runtime_error(out.string() + ": writing the pack file failed: " + describe(e));
  }
  file.commit();
  sum.n_windows = layout.n_windows;
  sum.n_draws = draws.size();
  sum.window = layout.window;
  sum.stride = layout.stride;
  sum.rate_hz = layout.rate_hz;
  sum.file_bytes = fs::file_size(out);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info(
      "packed {} windows of {} samples ({} draws, {} rejected by the exclusion rule) "
      "into {}: {:.1f} MB in {:.1f} s",
      sum.n_windows, sum.window, sum.n_draws, sum.rejected, out.string(),
      static_cast<double>(sum.file_bytes) / 1e6, secs);
  return sum;
}

// ---- reading -----------------------------------------------------------

namespace {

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

enum class Elem { f32, i32 };

/// Opens a dataset and checks its element type; returns its shape.
H5::DataSet open_checked(const H5::H5File& file, const std::string& fname, const std::string& name,
                         Elem elem, std::vector<hsize_t>* dims) {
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
  const bool ok = elem == Elem::f32 ? (t.getClass() == H5T_FLOAT && t.getSize() == 4)
                                    : (t.getClass() == H5T_INTEGER && t.getSize() == 4 &&
                                       H5Tget_sign(t.getId()) == H5T_SGN_2);
  if (!ok)
    fail(fname, "dataset " + name + ": expected dtype " +
                    (elem == Elem::f32 ? "float32" : "int32") + ", found " + type_name(t));
  const H5::DataSpace space = ds.getSpace();
  if (!space.isSimple()) fail(fname, "dataset " + name + ": expected a simple dataspace");
  dims->assign(static_cast<std::size_t>(space.getSimpleExtentNdims()), 0);
  space.getSimpleExtentDims(dims->data());
  return ds;
}

template <class T>
std::vector<T> read_dataset(const H5::H5File& file, const std::string& fname,
                            const std::string& name, Elem elem,
                            const std::vector<hsize_t>& expected_dims,
                            const std::string& dims_text) {
  std::vector<hsize_t> dims;
  H5::DataSet ds = open_checked(file, fname, name, elem, &dims);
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
  if (count > 0)
    ds.read(v.data(), elem == Elem::f32 ? H5::PredType::NATIVE_FLOAT : H5::PredType::NATIVE_INT32);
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
  p.protocol = read_str_attr(file, f, "protocol");
  if (p.protocol != kPackProtocol)
    fail(f, std::string("attribute protocol: expected '") + kPackProtocol + "', found '" +
                p.protocol + "'");
  const std::int64_t window = read_int_attr(file, f, "window");
  p.rate_hz = read_num_attr(file, f, "rate_hz");
  p.seed = read_int_attr(file, f, "seed");
  p.source = read_str_attr(file, f, "source");
  if (file.attrExists("kind")) p.kind = read_str_attr(file, f, "kind");
  if (!std::isfinite(p.rate_hz) || p.rate_hz <= 0.0)
    fail(f, "attribute rate_hz: expected a positive rate [Hz], found " + format_double(p.rate_hz));
  if (!expect.kind.empty() && p.kind != expect.kind)
    fail(f, "attribute kind: expected '" + expect.kind + "', found '" +
                (file.attrExists("kind") ? p.kind : std::string("(missing)")) + "'");

  std::vector<hsize_t> in_dims;
  open_checked(file, f, "/inputs", Elem::f32, &in_dims);
  if (in_dims.size() != 3 || in_dims[1] != 6)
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
  p.inputs = read_dataset<float>(file, f, "/inputs", Elem::f32, {N, 6, W}, nw);
  p.euler_deg = read_dataset<float>(file, f, "/targets/euler_deg", Elem::f32, {N, 3}, nw);
  p.scale = read_dataset<float>(file, f, "/targets/scale", Elem::f32, {N, 3}, nw);
  p.bias_beam = read_dataset<float>(file, f, "/targets/bias_beam", Elem::f32, {N, 4}, nw);
  p.trajectory = read_dataset<std::int32_t>(file, f, "/meta/trajectory", Elem::i32, {N}, nw);
  p.etc_index = read_dataset<std::int32_t>(file, f, "/meta/etc_index", Elem::i32, {N}, nw);
  p.start_index = read_dataset<std::int32_t>(file, f, "/meta/start_index", Elem::i32, {N}, nw);
  for (std::size_t i = 0; i < p.inputs.size(); ++i)
    if (!std::isfinite(p.inputs[i])) {
      const std::size_t w = i / (6 * W), c = i / W % 6, k = i % W;
      fail(f, "dataset /inputs: expected finite values, found " + format_double(p.inputs[i]) +
                  " at [" + std::to_string(w) + ", " + std::to_string(c) + ", " +
                  std::to_string(k) + "]");
    }
  return p;
}

}  // namespace

PackData read_pack(const fs::path& path, const PackExpect& expect) {
  const std::string f = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec))
    fail(f, "pack file: no such file (expected an HDF5 file written by dvl_pack)");
  if (!fs::is_regular_file(path, ec)) fail(f, "pack file: not a regular file");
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
    fail(f, "pack file: HDF5 cannot open or read it (corrupt or incomplete?): " + describe(e));
  }
}

}  // namespace dvlinit::train
