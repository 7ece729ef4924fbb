/// Writing a pack file (PROTOCOL section 6). Data flows: config -> every trajectory read and
/// checked -> ETC draws (one sampler) -> per draw: its windows (pack_cut.hpp) -> row buffers
/// that write whole chunks -> an in-memory HDF5 file -> its image, the digest of everything after
/// the user block stamped into it -> a pending file -> fsync + rename onto the target.
#include "dvlinit/train/pack_writer.hpp"

#include <H5Cpp.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <optional>
#include <stdexcept>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/progress.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/logs/log_trajectory.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "pack_cut.hpp"
#include "pack_digest.hpp"
#include "pack_h5.hpp"
#include "pack_sources.hpp"

namespace fs = std::filesystem;

namespace dvlinit::train {

namespace {

using detail::DrawWindows;
using detail::Layout;
namespace schema = pack_schema;

constexpr hsize_t kChunkRows = 256;  ///< windows per HDF5 chunk
constexpr int kDeflateLevel = 4;

/// A chunked, shuffled, deflated and Fletcher32-checksummed dataset of shape dims (dims[0] = rows).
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
  // Last in the pipeline, so that the checksum covers the bytes stored: HDF5 applies filters in
  // the order they are added when writing (and in reverse when reading); h5py orders them so.
  plist.setFletcher32();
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

/// Appends rows to a dataset of the schema (`rows` of them; W samples each when windowed),
/// writing whole chunks so that no compressed chunk is ever read back and rewritten.
template <class T>
class RowWriter {
 public:
  RowWriter(H5::H5File& file, const PackDataset& dataset, hsize_t rows, hsize_t window = 0)
      : dims_(detail::h5_shape(dataset, rows, window)),
        mem_type_(detail::memory_type(dataset.dtype)) {
    row_size_ = 1;
    for (std::size_t i = 1; i < dims_.size(); ++i) row_size_ *= dims_[i];
    ds_ = create_dataset(file, dataset.path, detail::file_type(dataset.dtype), dims_);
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

/// The window datasets of a pack, appended draw by draw.
class WindowTable {
 public:
  WindowTable(H5::H5File& file, hsize_t N, hsize_t W, bool dcnet)
      : inputs_(file, schema::kInputs, N, W),
        euler_(file, schema::kEulerDeg, N),
        scale_(file, schema::kScale, N),
        bias_(file, schema::kBiasBeam, N),
        trajectory_(file, schema::kTrajectory, N),
        etc_index_(file, schema::kEtcIndex, N),
        start_index_(file, schema::kStartIndex, N) {
    if (dcnet) perturb_ = std::make_unique<RowWriter<float>>(file, schema::kAlignPerturbDeg, N);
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
  auto table = [&](const PackDataset& dataset, const std::vector<float>& v) {
    RowWriter<float> w(file, dataset, D);
    w.append(v.data(), D);
    w.finish();
  };
  table(schema::kEtcEulerDeg, euler);
  table(schema::kEtcScalePct, scale);
  table(schema::kEtcBiasBeam, bias);
  table(schema::kEtcDvlStd, dvl_std);
  table(schema::kEtcGnssStd, gnss_std);
}

void write_pack_attributes(H5::H5File& file, const PackConfig& cfg, const Layout& l,
                           std::size_t n_draws) {
  write_attr(file, schema::kProtocolAttr, std::string(kPackProtocol));
  write_attr(file, schema::kKindAttr, cfg.kind);
  write_attr_i32(file, schema::kWindowAttr, l.window);
  write_attr_i32(file, schema::kStrideAttr, l.stride);
  write_attr(file, schema::kWindowSAttr, cfg.window_s);
  write_attr(file, schema::kStrideSAttr, cfg.stride_s);
  write_attr(file, schema::kRateHzAttr, l.rate_hz);
  write_attr(file, schema::kSeedAttr, cfg.seed);
  write_attr(file, schema::kBaseAttr, cfg.base);
  write_attr(file, schema::kSourceAttr, detail::source_text(cfg));
  write_attr(file, schema::kConfigAttr, config_json(cfg));
  write_attr(file, schema::kNWindowsAttr, static_cast<std::int64_t>(l.n_windows));
  write_attr(file, schema::kNDrawsAttr, static_cast<std::int64_t>(n_draws));
  write_attr_i32(file, schema::kDrawsPerTrajectoryAttr, cfg.draws_per_trajectory);
  write_attr(file, schema::kChannelsAttr, std::string(schema::kChannels));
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
  // Format 1.10 at least (superblock v3, object header v2): the metadata carries Jenkins
  // checksums. The user block holds the digest of the rest (pack_digest.hpp).
  H5::FileAccPropList fapl;
  fapl.setCore(std::size_t{16} << 20, false);
  fapl.setLibverBounds(H5F_LIBVER_V110, H5F_LIBVER_V110);
  H5::FileCreatPropList fcpl;
  fcpl.setUserblock(detail::kPackUserBlock);
  H5Pset_obj_track_times(fcpl.getId(), 0);  // the root group's header (v2) would record times
  H5::H5File file(out.target().filename().string(), H5F_ACC_TRUNC, fcpl, fapl);
  for (const char* group : schema::kGroups) create_group(file, group);
  WindowTable windows(file, static_cast<hsize_t>(l.n_windows), static_cast<hsize_t>(l.window),
                      cfg.kind == kPackDCNet);
  const noise::BaseVelocity base = noise::parse_base_velocity(cfg.base, "base");
  Progress progress("pack", draws.size(), "draw");
  std::size_t d = 0;
  for (std::size_t ti = 0; ti < trajs.size(); ++ti)
    for (int j = 0; j < l.draws_per_traj[ti]; ++j, ++d) {
      if (l.windows_per_traj[ti] > 0)
        windows.append(detail::draw_windows(cfg, base, align_model, trajs[ti], draws[d], d, j,
                                            l.windows_per_traj[ti], l));
      progress.tick(1, draws[d].name);
    }
  windows.finish();
  progress.finish();
  write_etc_table(file, draws);
  write_pack_attributes(file, cfg, l, draws.size());
  std::vector<char> image = file_image(file, out.target());
  file.close();
  detail::fix_image_superblock(image);
  detail::stamp_pack_digest(image);
  write_pending(out, [&](std::ostream& o) {
    o.write(image.data(), static_cast<std::streamsize>(image.size()));
  });
}

}  // namespace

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
  for (const detail::SourceTrajectory& src : detail::source_trajectories(cfg)) {
    Trajectory t;
    if (src.log.empty()) {
      t = logs::read_akit(src.dir, src.id);
    } else {
      logs::LogTrajectory lt =
          logs::read_log_trajectory(src.log, cfg.log_options, src.pack_id, cfg.log_rate_hz);
      if (install && !lt.has_body_rates)
        throw ConfigError("install: " + src.log +
                          " has no body rate (odometry's angular twist, --imu-topic), which the "
                          "lever arm of the installation terms needs");
      spdlog::info("pack: {} as trajectory {}: {}", src.log, src.pack_id, lt.description);
      t = std::move(lt.trajectory);
    }
    t.id = src.pack_id;
    // The installation terms and the debiasing describe the recorded data, not the simulated fleet.
    const bool recorded = src.pack_id < PackConfig::kFleetIdOffset || !src.log.empty();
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
  const Layout layout = detail::plan(cfg, trajs);
  PackSummary sum;
  const std::vector<noise::Etc> draws = pack_draws(cfg, &sum.rejected);
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  ensure_writable_dir(parent);

  // A failure or a kill before commit() leaves no file at all.
  PendingFile file(out);
  try {
    write_pack_file(file, cfg, align_model, trajs, draws, layout);
  } catch (const H5::Exception& e) {
    throw std::runtime_error(out.string() +
                             ": writing the pack file failed: " + detail::describe(e));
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

}  // namespace dvlinit::train
