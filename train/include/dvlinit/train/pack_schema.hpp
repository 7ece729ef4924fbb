#pragma once
/// The schema of a pack file (PROTOCOL section 6): its kinds, datasets (path, element type,
/// shape) and attributes, the one description that the writer (pack_writer.hpp) writes and
/// the reader (pack_reader.hpp) requires.
///
/// File layout (N windows, W samples, D draws):
///   /inputs                  float32 [N, 6, W]  [ref_x, ref_y, ref_z, dvl_x, dvl_y, dvl_z]
///   /targets/euler_deg       float32 [N, 3]     [phi, theta, psi] of T_d^b [deg]
///   /targets/scale           float32 [N, 3]     k = scale_pct / 100 [fraction]
///   /targets/bias_beam       float32 [N, 4]     per beam bias [m/s]
///   /meta/trajectory         int32   [N]        trajectory id
///   /meta/etc_index          int32   [N]        global draw index (row of /etc_table)
///   /meta/start_index        int32   [N]        first sample of the window
///   /meta/align_perturb_deg  float32 [N, 3]     dcnet only: rotation vector of T_hat [deg]
///   /etc_table/{euler_deg [D,3], scale_pct [D,3], bias_beam [D,4], dvl_std [D], gnss_std [D]}
///   attributes: protocol, kind, window, window_s, stride_s, stride, rate_hz, seed,
///               base, source, config (JSON), n_windows, n_draws
#include <cstdint>
#include <string>
#include <vector>

#include "dvlinit/core/protocol.hpp"

namespace dvlinit::train {

/// The kinds of pack (its "kind" attribute): the windows ResAlignNet is trained on (the measured
/// DVL) and those DCNet is trained on (the DVL aligned by T_hat).
inline constexpr const char* kPackResAlign = "resalign";
inline constexpr const char* kPackDCNet = "dcnet";

/// Protocol tag written to and required in every pack file.
inline constexpr const char* kPackProtocol = kProtocol;

/// True for a kind of pack (kPackResAlign or kPackDCNet).
bool is_pack_kind(const std::string& kind);

/// Element type of a dataset (little-endian in the file).
enum class PackDtype { f32, i32 };

/// One dataset of a pack file. Its shape is [rows] (cols 0), [rows, cols], or [rows, cols, W]
/// (windowed); rows is N for the windows' datasets and D for /etc_table's.
struct PackDataset {
  const char* path;       ///< absolute path in the file
  PackDtype dtype;        ///< element type
  int cols = 0;           ///< values per row (0: one, no second dimension)
  bool windowed = false;  ///< a last dimension of W samples
};

/// The datasets, the groups that hold them, and the attributes of a pack file.
namespace pack_schema {

inline constexpr PackDataset kInputs{"/inputs", PackDtype::f32, 6, true};
inline constexpr PackDataset kEulerDeg{"/targets/euler_deg", PackDtype::f32, 3};
inline constexpr PackDataset kScale{"/targets/scale", PackDtype::f32, 3};
inline constexpr PackDataset kBiasBeam{"/targets/bias_beam", PackDtype::f32, 4};
inline constexpr PackDataset kTrajectory{"/meta/trajectory", PackDtype::i32};
inline constexpr PackDataset kEtcIndex{"/meta/etc_index", PackDtype::i32};
inline constexpr PackDataset kStartIndex{"/meta/start_index", PackDtype::i32};
inline constexpr PackDataset kAlignPerturbDeg{"/meta/align_perturb_deg", PackDtype::f32, 3};
inline constexpr PackDataset kEtcEulerDeg{"/etc_table/euler_deg", PackDtype::f32, 3};
inline constexpr PackDataset kEtcScalePct{"/etc_table/scale_pct", PackDtype::f32, 3};
inline constexpr PackDataset kEtcBiasBeam{"/etc_table/bias_beam", PackDtype::f32, 4};
inline constexpr PackDataset kEtcDvlStd{"/etc_table/dvl_std", PackDtype::f32};
inline constexpr PackDataset kEtcGnssStd{"/etc_table/gnss_std", PackDtype::f32};

inline constexpr const char* kGroups[] = {"/targets", "/meta", "/etc_table"};

/// Attributes of the file's root (string, number, or integer as noted).
inline constexpr const char* kProtocolAttr = "protocol";   ///< string: kPackProtocol
inline constexpr const char* kKindAttr = "kind";           ///< string: a pack kind
inline constexpr const char* kWindowAttr = "window";       ///< int32: W [samples]
inline constexpr const char* kStrideAttr = "stride";       ///< int32 [samples]
inline constexpr const char* kWindowSAttr = "window_s";    ///< float64 [s]
inline constexpr const char* kStrideSAttr = "stride_s";    ///< float64 [s]
inline constexpr const char* kRateHzAttr = "rate_hz";      ///< float64 [Hz]
inline constexpr const char* kSeedAttr = "seed";           ///< int64
inline constexpr const char* kBaseAttr = "base";           ///< string: dvl | gt
inline constexpr const char* kSourceAttr = "source";       ///< string: what was packed
inline constexpr const char* kConfigAttr = "config";       ///< string: config_json
inline constexpr const char* kNWindowsAttr = "n_windows";  ///< int64: N
inline constexpr const char* kNDrawsAttr = "n_draws";      ///< int64: D
inline constexpr const char* kDrawsPerTrajectoryAttr = "draws_per_trajectory";  ///< int32
inline constexpr const char* kChannelsAttr = "channels";  ///< string: kChannels
/// The channels of /inputs, in order (the "channels" attribute).
inline constexpr const char* kChannels = "ref_x,ref_y,ref_z,dvl_x,dvl_y,dvl_z";

}  // namespace pack_schema

/// The shape of a dataset in a file of `rows` rows and windows of `window` samples.
std::vector<std::uint64_t> pack_shape(const PackDataset& dataset, std::uint64_t rows,
                                      std::uint64_t window = 0);

/// "float32" | "int32".
const char* dtype_name(PackDtype dtype);

}  // namespace dvlinit::train
