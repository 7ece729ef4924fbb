"""The Python module (import dvlinit) against the command-line tool it shares its estimator with.

Run by CTest under /usr/bin/python3 with PYTHONPATH at the build tree's package:
    /usr/bin/python3 tests/python/test_module.py --bin-dir build/bin
Each method's estimate on a window the test writes itself (a plain CSV log) is compared with
dvl_infer's on the same file: to 1e-4 deg and 1e-7 in k, b and the covariance. With
DVLINIT_AKIT_DIR set, the same on an A-KIT trajectory (the folder read by both).
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import numpy as np

import dvlinit

BIN_DIR = None
RATE_HZ = 1.0 / 1.0025062656641603  # the shipped models' rate (A-KIT's grid)
WINDOW = 25  # 25 s at that rate: the shipped models' window


def rotation(roll_deg, pitch_deg, yaw_deg):
    r, p, y = (math.radians(a) for a in (roll_deg, pitch_deg, yaw_deg))
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def simulated_window(seed=3, n=WINDOW, euler=(0.4, -1.2, 2.5), k=(0.004, -0.003, 0.002),
                     b=(0.002, -0.001, 0.003)):
    """A nearly constant-velocity window with small manoeuvres: v_b_ref and v_d_meas (FRD) of a
    DVL mounted at `euler` with per-axis scale k and bias b, and noise on both."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE_HZ
    v_b = np.stack([1.6 + 0.15 * np.sin(0.21 * t), 0.35 * np.sin(0.37 * t + 0.4),
                    0.2 * np.cos(0.29 * t)], axis=1)
    T = rotation(*euler)
    # v_b = T ((1 + k) .* v_d) + b  =>  v_d = (T^T (v_b - b)) ./ (1 + k)
    v_d = ((v_b - np.array(b)) @ T) / (1.0 + np.array(k))
    v_d += rng.normal(0.0, 0.01, v_d.shape)
    ref = v_b + rng.normal(0.0, 0.005, v_b.shape)
    return t, ref, v_d


def write_csv(path, t, ref, dvl):
    with open(path, "w") as f:
        f.write("time,dvl_x,dvl_y,dvl_z,ref_x,ref_y,ref_z\n")
        for i in range(len(t)):
            f.write("%.6f,%s,%s\n" % (t[i], ",".join("%.17g" % x for x in dvl[i]),
                                      ",".join("%.17g" % x for x in ref[i])))


def dvl_infer(calib, method, out, extra=()):
    cmd = [os.path.join(BIN_DIR, "dvl_infer"), "--calib", calib, "--method", method, "--out", out,
           "--threads", "1", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError("dvl_infer failed (%d): %s\n%s" % (r.returncode, " ".join(cmd),
                                                                  r.stderr[-2000:]))
    with open(os.path.join(out, "estimate.json")) as f:
        return json.load(f)


def sigma_list(v):
    return [None if x is None else x for x in v]


class Against(unittest.TestCase):
    """initialize() against dvl_infer on the same window."""

    def compare(self, py, cli):
        self.assertEqual(py["method"], cli["method"])
        np.testing.assert_allclose(py["euler_deg"], cli["euler_deg"], rtol=0, atol=1e-4)
        np.testing.assert_allclose(py["T_d_to_b"], np.array(cli["T_d_to_b"]), rtol=0, atol=1e-8)
        for key in ("k", "b"):
            np.testing.assert_allclose(py[key], cli[key], rtol=0, atol=1e-7, err_msg=key)
        for key in ("euler_sigma_deg", "k_sigma", "b_sigma"):
            want = np.array([np.nan if x is None else x for x in cli[key]], dtype=float)
            np.testing.assert_allclose(py[key], want, rtol=1e-6, atol=1e-9, err_msg=key)
        cov = np.array(cli["uncertainty"]["covariance"]["matrix"])
        self.assertEqual(py["covariance"].shape, (9, 9))
        np.testing.assert_allclose(py["covariance"], cov, rtol=1e-6, atol=1e-14)
        self.assertEqual(py["at_prior"], cli["uncertainty"]["at_prior"])
        self.assertEqual(py["fixed"], cli["uncertainty"]["fixed"])
        self.assertEqual(py["covariance_order"], cli["uncertainty"]["covariance"]["order"])

    def test_every_method_on_a_csv_window(self):
        t, ref, dvl = simulated_window()
        with tempfile.TemporaryDirectory() as tmp:
            csv = os.path.join(tmp, "window.csv")
            write_csv(csv, t, ref, dvl)
            w = dvlinit.calibration_window(csv, window_s=WINDOW / RATE_HZ, rate_hz=RATE_HZ)
            # The window dvl_infer cuts is the file's rows, as written (to the digits printed).
            np.testing.assert_allclose(w["v_d_meas"], dvl, rtol=0, atol=1e-12)
            np.testing.assert_allclose(w["v_b_ref"], ref, rtol=0, atol=1e-12)
            self.assertEqual(dvlinit.methods(), ["baseline", "physics", "resalign", "full"])
            for method in dvlinit.methods():
                with self.subTest(method=method):
                    py = dvlinit.initialize(w["v_b_ref"], w["v_d_meas"], w["rate_hz"],
                                            method=method, sensor="simulated",
                                            omega_b=w["omega_b"])
                    cli = dvl_infer(csv, method, os.path.join(tmp, method),
                                    ["--sensor", "simulated"])
                    self.compare(py, cli)
            # The estimate is the window's (not the prior's): near the terms it was made with.
            full = dvlinit.initialize(w["v_b_ref"], w["v_d_meas"], RATE_HZ, sensor="simulated")
            np.testing.assert_allclose(full["euler_deg"][1:], [-1.2, 2.5], atol=0.5)

    def test_akit_trajectory(self):
        akit = os.environ.get("DVLINIT_AKIT_DIR")
        if not akit:
            if os.environ.get("CI") in ("true", "1"):
                self.fail("DVLINIT_AKIT_DIR is not set in CI")
            self.skipTest("DVLINIT_AKIT_DIR is not set")
        folder = os.path.join(akit, "Trajectory7")
        w = dvlinit.calibration_window(folder, rate_hz=RATE_HZ, window_s=25.0)
        with tempfile.TemporaryDirectory() as tmp:
            # full: the installation posterior on the window, in both. The baseline models no
            # installation; dvl_infer --install auto gives it the whole calibration log's terms,
            # which a window alone does not have, so it is compared with none in both.
            for method, install in (("full", "auto"), ("baseline", "none")):
                with self.subTest(method=method):
                    py = dvlinit.initialize(w["v_b_ref"], w["v_d_meas"], w["rate_hz"],
                                            method=method, sensor=w["sensor"] or None,
                                            omega_b=w["omega_b"], install=install)
                    self.compare(py, dvl_infer(folder, method, os.path.join(tmp, method),
                                               ["--install", install]))


class Watch(unittest.TestCase):
    """dvlinit.watch against dvl_watch on the same log: the same reports and targets' times."""

    def test_watch_equals_the_tool(self):
        with tempfile.TemporaryDirectory() as d:
            t, ref, dvl = simulated_window(seed=8, n=120)
            path = os.path.join(d, "log.csv")
            write_csv(path, t, ref, dvl)
            cmd = [os.path.join(BIN_DIR, "dvl_watch"), "--calib", path, "--method", "physics",
                   "--every-s", "20", "--targets", "yaw=0.3,pitch=0.3", "--threads", "1",
                   "--out", os.path.join(d, "w")]
            r = subprocess.run(cmd, capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            with open(os.path.join(d, "w", "watch.json")) as f:
                cli = json.load(f)
            py = dvlinit.watch(path, every_s=20, targets="yaw=0.3,pitch=0.3", method="physics")
            self.assertEqual(len(py["reports"]), len(cli["reports"]))
            self.assertEqual(len(py["reports"]), 6)  # 20, 40, ..., 120 s of a 120.3 s log
            for a, b in zip(py["reports"], cli["reports"]):
                self.assertEqual(a["t_s"], b["t_s"])
                for term, v in b["terms"].items():
                    for key in ("value", "sigma"):
                        if v[key] is None:
                            self.assertIsNone(a["terms"][term][key], term)
                        else:
                            self.assertAlmostEqual(a["terms"][term][key], v[key], delta=1e-9 * max(1, abs(v[key])))
            self.assertEqual([x["reached_at_s"] for x in py["targets"]],
                             [x["reached_at_s"] for x in cli["targets"]])
            with self.assertRaises(dvlinit.ConfigError):
                dvlinit.watch(path, targets="heading=0.1", method="physics")
            # dvlinit.plan against dvl_plan on the same window.
            cmd = [os.path.join(BIN_DIR, "dvl_plan"), "--calib", path, "--method", "physics",
                   "--calib-window-s", "80", "--threads", "1", "--out", os.path.join(d, "p")]
            r = subprocess.run(cmd, capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            with open(os.path.join(d, "p", "plan.json")) as f:
                cli = json.load(f)
            py = dvlinit.plan(path, window_s=80, method="physics")
            self.assertEqual([x["text"] for x in py["ranking"]], [x["text"] for x in cli["ranking"]])
            for a, b in zip(py["ranking"], cli["ranking"]):
                for term, v in b["sigma_after"].items():
                    if v is not None:
                        self.assertAlmostEqual(a["sigma_after"][term], v, delta=1e-9 * max(1, abs(v)))
            self.assertEqual(py["not_reached"], cli["not_reached"])
            with self.assertRaises(dvlinit.ConfigError):
                dvlinit.plan(path, manoeuvres="hover:3", method="physics")


class Fields(unittest.TestCase):
    def setUp(self):
        _, self.ref, self.dvl = simulated_window()

    def test_fields_and_covariance(self):
        est = dvlinit.initialize(self.ref, self.dvl, RATE_HZ, sensor="simulated")
        for key in ("T_d_to_b", "euler_deg", "euler_sigma_deg", "k", "k_sigma", "b", "b_sigma",
                    "covariance", "at_prior", "method"):
            self.assertIn(key, est)
        self.assertEqual(est["T_d_to_b"].shape, (3, 3))
        T = est["T_d_to_b"]
        np.testing.assert_allclose(T @ T.T, np.eye(3), atol=1e-12)
        C = est["covariance"]
        np.testing.assert_allclose(C, C.T, atol=1e-15)
        self.assertGreater(np.linalg.eigvalsh(C).min(), 0.0)
        # sigma of k on the covariance's diagonal
        np.testing.assert_allclose(np.sqrt(np.diag(C)[3:6]), est["k_sigma"], rtol=1e-9)

    def test_baseline_fixes_b(self):
        est = dvlinit.initialize(self.ref, self.dvl, RATE_HZ, method="baseline",
                                 sensor="simulated")
        self.assertTrue(np.all(np.isnan(est["b_sigma"])))
        self.assertEqual(est["fixed"], ["b_x", "b_y", "b_z"])

    def test_correct(self):
        est = dvlinit.initialize(self.ref, self.dvl, RATE_HZ, method="physics", sensor="simulated")
        v = dvlinit.correct(self.dvl, est)
        A, c = est["correction"]["A"], est["correction"]["c"]
        np.testing.assert_allclose(v, self.dvl @ A.T + c, rtol=0, atol=1e-12)
        # Closer to the reference than the raw DVL.
        self.assertLess(np.sqrt(np.mean((v - self.ref) ** 2)),
                        0.5 * np.sqrt(np.mean((self.dvl - self.ref) ** 2)))

    def test_read_log(self):
        t, ref, dvl = simulated_window()
        with tempfile.TemporaryDirectory() as tmp:
            csv = os.path.join(tmp, "log.csv")
            write_csv(csv, t, ref, dvl)
            log = dvlinit.read_log(csv)
            self.assertEqual(log["format"], "csv")
            np.testing.assert_allclose(log["dvl"]["t_s"], t, rtol=0, atol=1e-6)  # %.6f
            np.testing.assert_allclose(log["dvl"]["v"], dvl, atol=1e-12)
            np.testing.assert_allclose(log["ref"]["v"], ref, atol=1e-12)
            self.assertTrue(log["dvl"]["valid"].all())
            self.assertIsNone(log["omega"])

    def test_releases_the_gil(self):
        # A Python thread keeps running while one long call runs in another. The calls last far
        # longer than Python's switch interval (5 ms): a call that held the GIL would stop the
        # counter for its whole length, so the ticks inside it would be none.
        with tempfile.TemporaryDirectory() as d:
            t, ref, dvl = simulated_window(seed=9, n=400)
            path = os.path.join(d, "log.csv")
            write_csv(path, t, ref, dvl)
            _, long_ref, long_dvl = simulated_window(seed=10, n=2000)  # about 0.1 s of physics
            calls = {
                "initialize": lambda: dvlinit.initialize(long_ref, long_dvl, RATE_HZ,
                                                         method="physics", sensor="simulated"),
                "watch": lambda: dvlinit.watch(path, every_s=5, method="physics"),
            }
            for name, call in calls.items():
                stamps = []
                stop = threading.Event()

                def count():
                    while not stop.is_set():
                        stamps.append(time.monotonic())
                        time.sleep(0.0005)

                counter = threading.Thread(target=count)
                counter.start()
                time.sleep(0.02)
                begin = time.monotonic()
                call()
                end = time.monotonic()
                stop.set()
                counter.join()
                inside = [x for x in stamps if begin + 0.01 < x < end - 0.01]
                duration = end - begin
                self.assertGreater(duration, 0.05, f"{name}: the call must outlast the switch interval")
                # At one tick per 0.5-1 ms, a released GIL gives hundreds; a held one none.
                self.assertGreater(len(inside), 0.2 * (duration - 0.02) / 0.001,
                                   f"{name}: {len(inside)} ticks in a {duration:.3f} s call")


class Errors(unittest.TestCase):
    def setUp(self):
        _, self.ref, self.dvl = simulated_window()

    def assert_value_error(self, pattern, *args, **kw):
        with self.assertRaises(ValueError) as e:
            dvlinit.initialize(*args, **kw)
        self.assertRegex(str(e.exception), pattern)

    def test_shape(self):
        self.assert_value_error(r"v_b_ref: expected shape \(N, 3\), got \(25, 2\)",
                                self.ref[:, :2], self.dvl, RATE_HZ)
        self.assert_value_error(r"v_d_meas: expected shape \(N, 3\), got \(75,\)",
                                self.ref, self.dvl.ravel(), RATE_HZ)
        self.assert_value_error(r"v_b_ref and v_d_meas: expected the same number of rows",
                                self.ref[:20], self.dvl, RATE_HZ)

    def test_dtype(self):
        self.assert_value_error(r"v_d_meas: expected a floating-point array.*int64",
                                self.ref, self.dvl.astype(np.int64), RATE_HZ)

    def test_nan(self):
        bad = self.dvl.copy()
        bad[7, 1] = np.nan
        self.assert_value_error(r"v_d_meas: expected finite values, row 7 column 1",
                                self.ref, bad, RATE_HZ)

    def test_method_and_rate(self):
        self.assert_value_error(r"method: expected baseline, physics, resalign or full",
                                self.ref, self.dvl, RATE_HZ, method="fancy")
        with self.assertRaises(dvlinit.ConfigError) as e:
            dvlinit.initialize(self.ref, self.dvl, 10.0, method="full")
        self.assertIn("rate_hz", str(e.exception))
        with self.assertRaises(dvlinit.ConfigError) as e:
            dvlinit.initialize(self.ref[:20], self.dvl[:20], RATE_HZ, method="full")
        self.assertIn("the models take at least 25", str(e.exception))
        self.assert_value_error(r"rate_hz: expected a finite rate > 0", self.ref, self.dvl, 0.0)

    def test_missing_log_and_sensor(self):
        with self.assertRaises(dvlinit.DataError) as e:
            dvlinit.read_log("/nonexistent/mission.mcap")
        self.assertIn("/nonexistent/mission.mcap", str(e.exception))
        with self.assertRaises(ValueError) as e:
            dvlinit.initialize(self.ref, self.dvl, RATE_HZ, method="physics",
                               sensor="no_such_sensor")
        self.assertIn("no_such_sensor", str(e.exception))

    def test_axes_that_disagree_with_the_prior_are_refused(self):
        # The DVL's velocity in FLU axes where FRD is expected: a half turn about x, which the
        # profile's prior cannot explain; refused, never answered with the prior.
        flu = self.dvl * np.array([1.0, -1.0, -1.0])
        with self.assertRaises(dvlinit.DataError) as e:
            dvlinit.initialize(self.ref, flu, RATE_HZ, method="physics", sensor="simulated")
        self.assertIn("flu", str(e.exception))


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    args, rest = ap.parse_known_args()
    BIN_DIR = args.bin_dir
    unittest.main(argv=[sys.argv[0], *rest], verbosity=2)
