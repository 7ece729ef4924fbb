#pragma once
/// Asynchronous sensor streams, as a vehicle's logs hold them (a ROS bag, a CSV of another
/// vehicle): every sensor at its own stamps, with jitter, dropouts and samples flagged invalid.
/// The initialization runs on regular windows at one rate; this file makes them:
///   - valid spans: the runs of valid DVL samples with no step longer than max_gap_s (a dropout
///     or a flagged sample splits a span);
///   - sampling a stream at a time t inside one of its spans: averaged over the 1 / rate around t
///     when the stream is faster than 1.5 x the rate (a 4 Hz DVL at 1 Hz, 50 Hz odometry), else
///     linearly interpolated between its two neighbours; never across a gap of its own;
///   - the calibration window: the first window_s of valid DVL data from start_s on, inside one
///     span and covered by the reference, on the grid t0 + i / rate.
/// Body-frame conventions: internally FRD (PROTOCOL section 1); an FLU input (REP-103) is turned
/// by P = diag(1, -1, -1) on reading, both its body and its DVL axes (ROS frames are all FLU).
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/frames.hpp"

namespace dvlinit::logs {

/// One sensor's samples at its own stamps.
struct Stream {
  std::string source;       ///< for messages: "mission.bag:/dvl/twist", "dvl.csv (vx, vy, vz)"
  std::vector<double> t_s;  ///< stamps [s], non-decreasing
  Series3 v;                ///< one row per stamp
  std::vector<char> valid;  ///< per sample; empty: all valid
  double step_s = 0.0;      ///< median step between valid samples, set by check_stream (0: not yet)
  std::size_t size() const { return t_s.size(); }
  bool is_valid(std::size_t i) const { return valid.empty() || valid[i] != 0; }
};

/// Throws DataError naming the source and the sample when a stamp goes backwards, a stamp is not
/// finite, or a valid sample's value is not finite; or when the stream has no valid sample.
/// Sets s.step_s.
void check_stream(Stream& s);
/// Median step between consecutive valid samples [s] (0 with fewer than two).
double median_step(const Stream& s);

/// A run of valid samples [begin, end) (indices into the stream) from t0_s to t1_s.
struct Span {
  std::size_t begin = 0, end = 0;
  double t0_s = 0.0, t1_s = 0.0;
  double duration_s() const { return t1_s - t0_s; }
};
/// The spans of a stream: a step longer than max_gap_s between valid samples, or an invalid
/// sample, ends one.
std::vector<Span> valid_spans(const Stream& s, double max_gap_s);
/// The gap of a stream by default: 2.5 of its median steps (a jittered stream keeps its spans,
/// a dropout of a few samples splits them).
double default_max_gap_s(const Stream& s);

/// The stream's value at t, or nothing when t lies in a gap of it (farther than max_gap_s from
/// its valid samples on either side, or between two that are farther apart), per the file
/// comment. `rate_hz` is the rate of the grid t belongs to.
std::optional<Vec3> sample_at(const Stream& s, double t, double rate_hz, double max_gap_s);

/// A regular window cut from streams.
struct StreamWindow {
  std::vector<double> time_s;    ///< t0 + i / rate_hz
  Series3 dvl, ref;              ///< at those times
  std::optional<Series3> omega;  ///< when an angular-rate stream is given
  double rate_hz = 0.0;
  Span span;                ///< the DVL span it lies in
  std::string description;  ///< "25 s from 12.3 s (span 2 of 3, 10.0-95.2 s)"
};

struct ResampleOptions {
  double rate_hz = 0.0;        ///< the grid's rate [Hz] (> 0)
  double dvl_max_gap_s = 0.0;  ///< 0: default_max_gap_s of the DVL
  double ref_max_gap_s = 0.0;  ///< 0: default_max_gap_s of the reference
};

/// The first window_s of valid DVL data at or after start_s (relative to the DVL's first stamp)
/// that lies inside one span and that the reference (and omega, when given) covers; throws
/// DataError naming the sources, the spans found and what was expected when there is none.
StreamWindow calibration_window(const Stream& dvl, const Stream& ref, const Stream* omega,
                                double start_s, double window_s, const ResampleOptions& options);

/// Calibration window [start, start + count) in samples for a trajectory; throws
/// DataError naming the trajectory when it does not fit.
std::pair<std::size_t, std::size_t> window_samples(const Trajectory& traj, double start_s,
                                                   double window_s);
/// Same for any log: its name (for messages), length [samples] and rate [Hz].
std::pair<std::size_t, std::size_t> window_samples(const std::string& source, std::size_t samples,
                                                   double rate_hz, double start_s, double window_s);

/// A stream of regular samples (an A-KIT series), every sample valid.
Stream stream_of(const std::string& source, const std::vector<double>& time_s, const Series3& v);

}  // namespace dvlinit::logs
