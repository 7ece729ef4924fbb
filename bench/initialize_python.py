"""The Python side of bench_initialize: dvlinit.initialize on the same window of the same log, per
method, median and p90 over N calls after a warm-up (needs PYTHONPATH at the package).
    initialize_python.py LOG CALLS THREADS [METHODS] [SENSOR]"""
import json
import sys
import time

import dvlinit


def main():
    log, calls, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    methods = (sys.argv[4] if len(sys.argv) > 4 else "physics,full").split(",")
    sensor = sys.argv[5] if len(sys.argv) > 5 else None
    dvlinit.set_threads(threads)
    w = dvlinit.calibration_window(log, window_s=25.0)
    sensor = sensor or w["sensor"] or None
    out = {"impl": "python", "calls": calls, "samples": len(w["v_d_meas"]), "methods": {}}
    for m in methods:
        for _ in range(5):  # warm-up (loads the models)
            dvlinit.initialize(w["v_b_ref"], w["v_d_meas"], w["rate_hz"], method=m, sensor=sensor)
        us = []
        for _ in range(calls):
            t0 = time.perf_counter()
            dvlinit.initialize(w["v_b_ref"], w["v_d_meas"], w["rate_hz"], method=m, sensor=sensor)
            us.append((time.perf_counter() - t0) * 1e6)
        us.sort()
        out["methods"][m] = {"median_us": us[len(us) // 2], "p90_us": us[len(us) * 9 // 10]}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
