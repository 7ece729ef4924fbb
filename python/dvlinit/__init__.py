"""dvlinit: DVL alignment and calibration from a short calibration window, from Python.

The same estimator as the command-line tools (dvl_infer): one window of the reference velocity
in the body frame and the DVL's velocity in its own frame, both FRD (forward-right-down, as
docs/PROTOCOL.md section 1 states), (N, 3) numpy arrays at one rate.

    import dvlinit
    w = dvlinit.calibration_window("mission.mcap", ref_topic="/nav/odom", rate_hz=0.9975)
    est = dvlinit.initialize(w["v_b_ref"], w["v_d_meas"], w["rate_hz"], sensor="akit")
    v_b = dvlinit.correct(log_dvl, est)

Errors are Python exceptions with the tools' messages: dvlinit.DataError (bad data: names the
file or argument) and dvlinit.ConfigError (bad options), both ValueErrors; an array of the wrong
shape or dtype, or holding NaN, raises ValueError naming the argument.

The shipped data (sensor profiles, pretrained models) is found beside the package (installed:
<prefix>/share/dvlinit; a build tree: the source tree), or in $DVLINIT_DATA_DIR.
"""
import numpy as np

from ._dvlinit import ConfigError, DataError, set_threads, data_dir  # noqa: F401
from . import _dvlinit

__all__ = ["initialize", "correct", "read_log", "calibration_window", "watch", "plan", "methods", "set_threads",
           "data_dir", "DataError", "ConfigError"]

def methods():
    """The methods initialize takes: baseline, physics, resalign, full."""
    return list(_dvlinit.methods())


def initialize(v_b_ref, v_d_meas, rate_hz, method="full", sensor=None, model_dir=None,
               dcnet_prior=False, install="auto", omega_b=None):
    """The DVL's alignment and calibration from one calibration window.

    v_b_ref: (N, 3) reference velocity, body frame FRD [m/s]; v_d_meas: (N, 3) DVL velocity, DVL
    frame FRD [m/s]; rate_hz: their rate. method: one of methods() ("neural" is full); the
    networks' methods take their window (25 samples at about 1 Hz for the shipped models). sensor: a sensor
    profile name (akit, simulated, generic) or a profile file (default: generic). model_dir: the
    folder of resalignnet.pt and dcnet.pt (default: the shipped models).

    Returns a dict with the fields of estimate.json (PROTOCOL section 6): T_d_to_b (3x3),
    euler_deg, euler_sigma_deg, k, k_sigma, b, b_sigma (numpy; a sigma the method does not
    estimate is NaN, its field `fixed` lists them), covariance (9x9, order roll, pitch, yaw as the
    rotation error vector [rad], k_x..k_z, b_x..b_z [m/s]), covariance_order, at_prior, method,
    uncertainty, correction (A, c of v_b = A v_d_meas + c), sensor and prior_agreement.
    install: "auto" (the installation posterior: the DVL's time offset, and with omega_b, (N, 3)
    body rates [rad/s], its lever arm, estimated with the other terms; PROTOCOL section 4c) or
    "none" (the 9 terms alone, the seed's protocol). With the installation, `installation` holds
    dt and the lever arm with their sigmas, and `this_log` sigma (a), this log's installation.
    Raises DataError where the window and the profile's prior disagree (the DVL's axes).
    """
    return _dvlinit.initialize(v_b_ref, v_d_meas, float(rate_hz), str(method),
                               "" if sensor is None else str(sensor),
                               "" if model_dir is None else str(model_dir), bool(dcnet_prior),
                               str(install), omega_b)


def correct(v_d_meas, estimate):
    """The corrected body velocity v_b = A v_d_meas + c, (N, 3), of an initialize() result (or an
    estimate.json loaded with json.load: the same `correction` fields)."""
    try:
        corr = estimate["correction"]
        A, c = corr["A"], corr["c"]
    except (KeyError, TypeError):
        raise ValueError("dvlinit: estimate: expected a dict with correction.A and correction.c, "
                         "as initialize() returns it or estimate.json holds it") from None
    return _dvlinit.correct(v_d_meas, np.asarray(A, dtype=np.float64),
                            np.asarray(c, dtype=np.float64))


def _log_args(dvl_topic, ref_topic, imu_topic, dvl_frame, body_frame, csv_map, data):
    return (dvl_topic, ref_topic, imu_topic or "", dvl_frame or "", body_frame, csv_map or "",
            data or "")


def read_log(path, dvl_topic="/dvl/twist", ref_topic="/nav/odom", imu_topic=None,
             dvl_frame=None, body_frame="flu", csv_map=None, data=None):
    """A log as dvl_infer reads it (A-KIT folder or id with data=, CSV with csv_map=, ROS 1 bag,
    MCAP, db3 or rosbag2 folder), the flags of the tools as keywords.

    Returns a dict: dvl, ref and omega (None when absent), each {t_s (N,), v (N, 3), valid (N,)
    bool, source}; the DVL in its own frame and the reference in the body frame, both FRD, as
    initialize takes them; and name, source, format, body_frame (the input's convention),
    dvl_axes (as read), sensor (the profile the log names), rate_hz, regular, warnings.
    """
    return _dvlinit.read_log(str(path), *_log_args(dvl_topic, ref_topic, imu_topic, dvl_frame,
                                                   body_frame, csv_map, data))


def calibration_window(path, start_s=0.0, window_s=25.0, rate_hz=None, dvl_topic="/dvl/twist",
                       ref_topic="/nav/odom", imu_topic=None, dvl_frame=None, body_frame="flu",
                       csv_map=None, data=None):
    """The calibration window of a log exactly as dvl_infer cuts it (--calib-start-s,
    --calib-window-s, --rate-hz; rate_hz None: the log's own, dvl_infer's default is the models'
    rate): {v_b_ref, v_d_meas (N, 3), omega_b (N, 3) body rates or None, t_s, rate_hz,
    description, source, sensor, dvl_axes}."""
    return _dvlinit.calibration_window(str(path), *_log_args(dvl_topic, ref_topic, imu_topic,
                                                             dvl_frame, body_frame, csv_map, data),
                                       0.0 if rate_hz is None else float(rate_hz),
                                       float(start_s), float(window_s))


def watch(path, every_s=5.0, targets="yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1", method="full",
          sensor=None, model_dir=None, install="auto", start_s=0.0, first_s=0.0, max_s=0.0,
          dvl_topic="/dvl/twist", ref_topic="/nav/odom", imu_topic=None, dvl_frame=None,
          body_frame="flu", csv_map=None, data=None):
    """dvl_watch on a log (PROTOCOL section 6): every every_s of data, dvl_infer's estimate of the
    window from start_s to there, and when each term's sigma (sigma (a), this log's installation)
    reaches its target ("NAME=SIGMA,...": roll, pitch, yaw [deg], k_* [%], b_* [mm/s], dt [s],
    l_* [m]). Returns watch.json as a dict: log, method, targets (term, sigma, unit, reached_at_s
    or None), complete, reports (t_s, samples, sigma, terms {name: {value, sigma}}, events)."""
    return _dvlinit.watch(str(path), *_log_args(dvl_topic, ref_topic, imu_topic, dvl_frame,
                                                body_frame, csv_map, data),
                          float(start_s), float(first_s), float(every_s), float(max_s),
                          str(targets), str(method), sensor or "", model_dir or "", str(install))


def plan(path, window_s=100.0, start_s=0.0,
         manoeuvres="straight:60,turn:90,turn:180,speed:0.5,depth:10,zigzag:20",
         targets="yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1", turn_rate_dps=3.0, current_along_mps=0.0,
         method="full", sensor=None, model_dir=None, install="auto", dvl_topic="/dvl/twist",
         ref_topic="/nav/odom", imu_topic=None, dvl_frame=None, body_frame="flu", csv_map=None,
         data=None):
    """dvl_plan on a log (PROTOCOL section 6): from the window [start_s, start_s + window_s),
    each candidate manoeuvre ("KIND:AMOUNT,...": straight s, turn deg, speed m/s, depth m, zigzag
    deg) with every term's predicted sigma (a) and the time it meets each target, ranked. Returns
    plan.json as a dict: log, window, vehicle, now, ranking, not_reached."""
    return _dvlinit.plan(str(path), *_log_args(dvl_topic, ref_topic, imu_topic, dvl_frame,
                                               body_frame, csv_map, data),
                         float(start_s), float(window_s), str(manoeuvres), str(targets),
                         float(turn_rate_dps), float(current_along_mps), str(method),
                         sensor or "", model_dir or "", str(install))
