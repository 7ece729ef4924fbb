// _dvlinit: the compiled half of the Python package dvlinit (python/dvlinit/__init__.py is the
// other, which turns what this returns into numpy arrays and dicts). Thin: every estimate goes
// through pipeline/initialize.hpp, as dvl_infer's does, and every log through logs::read_log.
// Arrays are checked here, before any work: (N, 3), a floating dtype, finite; a ValueError names
// the argument and what was expected. The estimator runs without the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>
#include <optional>

#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/logs/frames.hpp"
#include "dvlinit/logs/read.hpp"
#include "dvlinit/logs/streams.hpp"
#include "dvlinit/pipeline/initialize.hpp"
#include "dvlinit/pipeline/log_estimator.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/plan.hpp"

namespace py = pybind11;
using namespace dvlinit;

namespace {

/// An (N, 3) array of a floating dtype, every value finite, as a Series3; ValueError otherwise.
Series3 series3(const py::array& a, const char* name) {
  const std::string arg = std::string("dvlinit: ") + name;
  if (a.dtype().kind() != 'f')
    throw py::value_error(arg +
                          ": expected a floating-point array (float64 or float32), got dtype " +
                          py::str(a.dtype()).cast<std::string>());
  if (a.ndim() != 2 || a.shape(1) != 3) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i)
      shape += (i ? ", " : "") + std::to_string(a.shape(i));
    throw py::value_error(arg + ": expected shape (N, 3), got " + shape +
                          (a.ndim() == 1 ? ",)" : ")"));
  }
  const auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!d) throw py::value_error(arg + ": cannot be read as float64");
  const auto v = d.unchecked<2>();
  Series3 out(v.shape(0), 3);
  for (py::ssize_t i = 0; i < v.shape(0); ++i)
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(v(i, k)))
        throw py::value_error(arg + ": expected finite values, row " + std::to_string(i) +
                              " column " + std::to_string(k) + " is " + std::to_string(v(i, k)));
      out(i, k) = v(i, k);
    }
  return out;
}

py::array_t<double> numpy3(const Series3& s) {
  py::array_t<double> a({static_cast<py::ssize_t>(s.rows()), py::ssize_t{3}});
  auto w = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < s.rows(); ++i)
    for (int k = 0; k < 3; ++k) w(i, k) = s(i, k);
  return a;
}

/// A JSON value as Python objects (null: None, arrays: lists, objects: dicts).
py::object to_python(const nlohmann::ordered_json& j) {
  switch (j.type()) {
    case nlohmann::ordered_json::value_t::null:
      return py::none();
    case nlohmann::ordered_json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case nlohmann::ordered_json::value_t::number_integer:
      return py::int_(j.get<long long>());
    case nlohmann::ordered_json::value_t::number_unsigned:
      return py::int_(j.get<unsigned long long>());
    case nlohmann::ordered_json::value_t::number_float:
      return py::float_(j.get<double>());
    case nlohmann::ordered_json::value_t::string:
      return py::str(j.get_ref<const std::string&>());
    case nlohmann::ordered_json::value_t::array: {
      py::list l(j.size());
      for (std::size_t i = 0; i < j.size(); ++i) l[i] = to_python(j[i]);
      return std::move(l);
    }
    case nlohmann::ordered_json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = to_python(v);
      return std::move(d);
    }
    default:
      return py::none();  // binary and discarded values: never in an estimate
  }
}

/// A JSON array of numbers (or of rows of numbers) as a float64 numpy array; null is NaN (a
/// sigma the method does not estimate).
py::array_t<double> numpy_of(const nlohmann::ordered_json& j) {
  const bool matrix = !j.empty() && j[0].is_array();
  const auto rows = static_cast<py::ssize_t>(j.size());
  const auto cols = matrix ? static_cast<py::ssize_t>(j[0].size()) : py::ssize_t{1};
  py::array_t<double> a = matrix ? py::array_t<double>({rows, cols}) : py::array_t<double>(rows);
  double* out = a.mutable_data();
  auto number = [](const nlohmann::ordered_json& v) {
    return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>();
  };
  for (py::ssize_t r = 0; r < rows; ++r)
    for (py::ssize_t c = 0; c < cols; ++c) out[r * cols + c] = number(matrix ? j[r][c] : j[r]);
  return a;
}

/// estimate.json's fields for one window as initialize() returns them (PROTOCOL section 6a):
/// the terms and matrices as numpy arrays, the rest as Python objects.
py::dict initialize(const py::array& ref_a, const py::array& dvl_a, double rate_hz,
                    const std::string& method, const std::string& sensor,
                    const std::string& model_dir, bool dcnet_prior, const std::string& install,
                    const py::object& omega_a) {
  const Series3 ref = series3(ref_a, "v_b_ref"), dvl = series3(dvl_a, "v_d_meas");
  if (install != "auto" && install != "none")
    throw py::value_error("dvlinit: install: expected 'auto' or 'none', got '" + install + "'");
  std::optional<Series3> omega;
  if (!omega_a.is_none()) omega = series3(omega_a.cast<py::array>(), "omega_b");
  if (ref.rows() != dvl.rows())
    throw py::value_error("dvlinit: v_b_ref and v_d_meas: expected the same number of rows, got " +
                          std::to_string(ref.rows()) + " and " + std::to_string(dvl.rows()));
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    throw py::value_error("dvlinit: rate_hz: expected a finite rate > 0 [Hz], got " +
                          std::to_string(rate_hz));
  nlohmann::ordered_json est;
  {
    py::gil_scoped_release release;
    est = pipeline::initialize_window_json(
        ref, dvl, rate_hz, {method, sensor, model_dir, dcnet_prior, install == "auto"},
        omega ? &*omega : nullptr);
  }
  py::dict d = to_python(est);
  for (const char* key :
       {"T_d_to_b", "euler_deg", "euler_sigma_deg", "k", "k_sigma", "b", "b_sigma"})
    d[key] = numpy_of(est[key]);
  const auto& unc = est["uncertainty"];
  const bool stated = unc.value("stated", false);
  d["covariance"] = stated ? py::object(numpy_of(unc["covariance"]["matrix"])) : py::none();
  d["covariance_order"] = stated ? to_python(unc["covariance"]["order"]) : py::none();
  d["at_prior"] = to_python(unc.value("at_prior", nlohmann::ordered_json::array()));
  d["fixed"] = to_python(unc.value("fixed", nlohmann::ordered_json::array()));
  py::dict corr = d["correction"];
  corr["A"] = numpy_of(est["correction"]["A"]);
  corr["c"] = numpy_of(est["correction"]["c"]);
  return d;
}

py::array_t<double> correct(const py::array& dvl_a, const py::array& A_a, const py::array& c_a) {
  const Series3 dvl = series3(dvl_a, "v_d_meas");
  const auto A = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(A_a);
  const auto c = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(c_a);
  if (!A || A.ndim() != 2 || A.shape(0) != 3 || A.shape(1) != 3 || !c || c.ndim() != 1 ||
      c.shape(0) != 3)
    throw py::value_error(
        "dvlinit: estimate: expected correction.A (3 x 3) and correction.c (3), as initialize "
        "returns them");
  pipeline::Correction corr;
  for (int r = 0; r < 3; ++r) {
    corr.c[r] = c.at(r);
    for (int k = 0; k < 3; ++k) corr.A(r, k) = A.at(r, k);
  }
  return numpy3(corr.apply(dvl));
}

logs::LogOptions log_options(const std::string& dvl_topic, const std::string& ref_topic,
                             const std::string& imu_topic, const std::string& dvl_frame,
                             const std::string& body_frame, const std::string& csv_map,
                             const std::string& data_dir) {
  logs::LogOptions o;
  o.data_dir = data_dir;
  o.csv_map = csv_map;
  if (!dvl_topic.empty()) o.topics.dvl = dvl_topic;
  if (!ref_topic.empty()) o.topics.reference = ref_topic;
  o.topics.imu = imu_topic;
  o.topics.body_frame = logs::parse_body_frame(body_frame, "body_frame");
  if (!dvl_frame.empty()) logs::parse_dvl_axes(dvl_frame, "dvl_frame");
  o.topics.dvl_frame = dvl_frame;
  return o;
}

py::dict stream_dict(const logs::Stream& s) {
  py::dict d;
  d["t_s"] = py::array_t<double>(static_cast<py::ssize_t>(s.t_s.size()), s.t_s.data());
  d["v"] = numpy3(s.v);
  py::array_t<bool> valid(static_cast<py::ssize_t>(s.size()));
  auto w = valid.mutable_unchecked<1>();
  for (std::size_t i = 0; i < s.size(); ++i) w(static_cast<py::ssize_t>(i)) = s.is_valid(i);
  d["valid"] = valid;
  d["source"] = s.source;
  return d;
}

py::dict log_dict(const std::string& path, const logs::LogOptions& options) {
  logs::VehicleLog log;
  {
    py::gil_scoped_release release;
    log = logs::read_log(path, options);
  }
  py::dict d;
  d["name"] = log.name;
  d["source"] = log.source;
  d["format"] = log.format;
  d["body_frame"] = logs::body_frame_name(log.body_frame);
  d["dvl_axes"] = log.dvl_axes;
  d["sensor"] = log.sensor;
  d["rate_hz"] = log.rate_hz;
  d["regular"] = log.regular;
  d["warnings"] = log.warnings;
  d["dvl"] = stream_dict(log.dvl);
  d["ref"] = log.ref ? py::object(stream_dict(*log.ref)) : py::object(py::none());
  d["omega"] = log.omega ? py::object(stream_dict(*log.omega)) : py::object(py::none());
  return d;
}

py::dict calibration_window(const std::string& path, const logs::LogOptions& options,
                            double rate_hz, double start_s, double window_s) {
  py::dict d;
  logs::VehicleLog log;
  logs::StreamWindow win;
  {
    py::gil_scoped_release release;
    log = logs::read_log(path, options);
    win = logs::log_calibration_window(log, rate_hz > 0 ? rate_hz : log.rate_hz, start_s, window_s);
  }
  d["v_b_ref"] = numpy3(win.ref);
  d["v_d_meas"] = numpy3(win.dvl);
  d["omega_b"] = win.omega ? py::object(numpy3(*win.omega)) : py::none();
  d["t_s"] = py::array_t<double>(static_cast<py::ssize_t>(win.time_s.size()), win.time_s.data());
  d["rate_hz"] = win.rate_hz;
  d["description"] = win.description;
  d["source"] = log.source;
  d["sensor"] = log.sensor;
  d["dvl_axes"] = log.dvl_axes;
  return d;
}

}  // namespace

/// The estimator's options of the module's keywords (the shipped networks for model_dir "").
pipeline::LogEstimatorOptions estimator_options(const std::string& method,
                                                const std::string& sensor,
                                                const std::string& model_dir,
                                                const std::string& install) {
  pipeline::LogEstimatorOptions eo;
  eo.method = pipeline::window_method(method, "method");
  eo.sensor = sensor;
  eo.install = install;
  if (pipeline::uses_networks(eo.method)) {
    const std::filesystem::path dir = model_dir.empty()
                                          ? shipped_path(kPretrainedModels, "model_dir")
                                          : std::filesystem::path(model_dir);
    eo.resalign = (dir / "resalignnet.pt").string();
    eo.dcnet = (dir / "dcnet.pt").string();
  }
  return eo;
}

/// dvlinit.watch: dvl_watch's run over a log (no --follow, no pacing), its watch.json as a dict.
py::dict watch(const std::string& path, const logs::LogOptions& options,
               const pipeline::WatchOptions& wo, const std::string& targets_text,
               const std::string& method, const std::string& sensor, const std::string& model_dir,
               const std::string& install) {
  const pipeline::TermTargets targets = pipeline::parse_targets(targets_text, "targets");
  nlohmann::ordered_json summary;
  {
    py::gil_scoped_release release;
    const logs::VehicleLog log = logs::read_log(path, options);
    const pipeline::LogEstimator estimator(log,
                                           estimator_options(method, sensor, model_dir, install));
    const auto run = pipeline::watch_log(estimator, wo, targets);
    if (run.reports.empty())
      throw DataError(path, 0, 0,
                      "watch: the log holds no window of " + std::to_string(run.first_s) +
                          " s from " + std::to_string(wo.start_s) + " s");
    summary = run.summary(estimator, wo);
  }
  return to_python(summary);
}

/// dvlinit.plan: dvl_plan's prediction on a log's window, its plan.json as a dict.
py::dict plan(const std::string& path, const logs::LogOptions& options, double start_s,
              double window_s, const std::string& manoeuvres, const std::string& targets_text,
              double turn_rate_dps, double current_along_mps, const std::string& method,
              const std::string& sensor, const std::string& model_dir, const std::string& install) {
  const auto targets = pipeline::parse_targets(targets_text, "targets");
  const auto candidates = pipeline::parse_manoeuvres(manoeuvres, "manoeuvres");
  if (!(turn_rate_dps > 0)) throw py::value_error("dvlinit: turn_rate_dps: expected a value > 0");
  nlohmann::ordered_json j;
  {
    py::gil_scoped_release release;
    const logs::VehicleLog log = logs::read_log(path, options);
    const pipeline::LogEstimator estimator(log,
                                           estimator_options(method, sensor, model_dir, install));
    const auto fit =
        estimator.estimate(estimator.window(start_s, window_s, false), start_s, window_s);
    const auto vehicle =
        pipeline::plan_vehicle(fit.window, fit.correction, current_along_mps, turn_rate_dps);
    auto shown = [&](const pipeline::Correction& c) { return pipeline::as_logged(c, log); };
    j["log"] = log.source;
    j["window"] = {{"start_s", start_s}, {"window_s", window_s}};
    j.update(pipeline::plan_json(
        vehicle, pipeline::read_terms(shown(fit.correction)),
        pipeline::plan_manoeuvres(fit.correction, vehicle, candidates, targets, shown), targets));
  }
  return to_python(j);
}

PYBIND11_MODULE(_dvlinit, m) {
  m.doc() = "dvlinit's compiled core (use the package dvlinit)";
  pipeline::set_torch_threads(default_threads());
  static py::exception<DataError> data_error(m, "DataError", PyExc_ValueError);
  static py::exception<ConfigError> config_error(m, "ConfigError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const DataError& e) {
      data_error(e.what());
    } catch (const ConfigError& e) {
      config_error(e.what());
    }
  });
  m.def("methods", [] { return pipeline::window_methods(); });
  m.def("initialize", &initialize);
  m.def("correct", &correct);
  m.def("read_log", [](const std::string& path, const std::string& dvl_topic,
                       const std::string& ref_topic, const std::string& imu_topic,
                       const std::string& dvl_frame, const std::string& body_frame,
                       const std::string& csv_map, const std::string& data) {
    return log_dict(
        path, log_options(dvl_topic, ref_topic, imu_topic, dvl_frame, body_frame, csv_map, data));
  });
  m.def("calibration_window", [](const std::string& path, const std::string& dvl_topic,
                                 const std::string& ref_topic, const std::string& imu_topic,
                                 const std::string& dvl_frame, const std::string& body_frame,
                                 const std::string& csv_map, const std::string& data,
                                 double rate_hz, double start_s, double window_s) {
    return calibration_window(
        path, log_options(dvl_topic, ref_topic, imu_topic, dvl_frame, body_frame, csv_map, data),
        rate_hz, start_s, window_s);
  });
  m.def("watch", [](const std::string& path, const std::string& dvl_topic,
                    const std::string& ref_topic, const std::string& imu_topic,
                    const std::string& dvl_frame, const std::string& body_frame,
                    const std::string& csv_map, const std::string& data, double start_s,
                    double first_s, double every_s, double max_s, const std::string& targets,
                    const std::string& method, const std::string& sensor,
                    const std::string& model_dir, const std::string& install) {
    pipeline::WatchOptions wo;
    wo.start_s = start_s, wo.first_s = first_s, wo.every_s = every_s, wo.max_s = max_s;
    if (!(every_s > 0)) throw py::value_error("dvlinit: every_s: expected a value > 0");
    return watch(path,
                 log_options(dvl_topic, ref_topic, imu_topic, dvl_frame, body_frame, csv_map, data),
                 wo, targets, method, sensor, model_dir, install);
  });
  m.def("plan", [](const std::string& path, const std::string& dvl_topic,
                   const std::string& ref_topic, const std::string& imu_topic,
                   const std::string& dvl_frame, const std::string& body_frame,
                   const std::string& csv_map, const std::string& data, double start_s,
                   double window_s, const std::string& manoeuvres, const std::string& targets,
                   double turn_rate_dps, double current_along_mps, const std::string& method,
                   const std::string& sensor, const std::string& model_dir,
                   const std::string& install) {
    return plan(path,
                log_options(dvl_topic, ref_topic, imu_topic, dvl_frame, body_frame, csv_map, data),
                start_s, window_s, manoeuvres, targets, turn_rate_dps, current_along_mps, method,
                sensor, model_dir, install);
  });
  m.def("set_threads", [](int n) {
    if (n < 1)
      throw py::value_error("dvlinit: threads: expected at least 1, got " + std::to_string(n));
    pipeline::set_torch_threads(n);
  });
  m.def("data_dir", [] { return data_dir("DVLINIT_DATA_DIR").string(); });
}
