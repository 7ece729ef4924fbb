#!/usr/bin/python3
"""The benchmark suite behind scripts/bench.sh: every figure of docs/PERFORMANCE.md,
dvlinit against the Python PyTorch reference in this folder, measured in the same
run on the same machine, interleaved (the order alternates every repeat) and
summarised by the median of the repeats; writes bench/results.json atomically
and prints the table.

  figure 1  train   training throughput (samples/s), ResAlignNet and DCNet, W = 25,
                    batch 64 and 256, 1 and 2 threads: train_resalign/train_dcnet
                    (train_samples_per_s of metrics.csv) against train_python.py
  figure 2  epoch   one training epoch on the packed public split, wall time of the
                    whole process (data loading included): train_* --epochs 1
                    against train_python.py --epoch (h5py + DataLoader)
  figure 3  latency single-window latency of ResAlignNet + DCNet (batch 1, 1 thread,
                    median and p99 over 1000 calls) and batch-256 throughput:
                    bench_latency (TorchScript) against latency_python.py (eager, and
                    --jit: the TorchScript files through torch.jit.load)
  figure 4  infer   dvl_infer on 100 logs of 400 s: wall time and peak RSS
  figure 5  gemm    achieved GFLOP/s of training and inference as a fraction of the
                    GEMM peak (torch::mm 1024 x 1024 float32, bench_gemm), FLOPs per
                    window from bench_flops (checked against flops_python.py)
  figure 6  ddp     data-parallel scaling: global samples/s of 2 ranks x 1 thread
                    (torchrun, Gloo on loopback) against 2 x one rank x 1 thread at the
                    same per-rank batch, with the all-reduce's share of the step time,
                    the all-reduce overlapped with backward and after it

  figure 7  logs    reading 1-hour vehicle logs: a ROS 1 bag (log_bench read, and dvl_infer
                    --method baseline as a user runs it) against Python's rosbag reading the
                    same two topics; an MCAP in zstd and in uncompressed chunks (log_bench
                    read) against `cat FILE > /dev/null` and `zstd -d -c` of the same bytes

  /usr/bin/python3 bench/run_bench.py [--quick] [--only train,epoch,latency,infer,gemm,ddp,logs]
      [--repeats N] [--build-dir build] [--data DIR] [--work runs/bench] [--out bench/results.json]
  /usr/bin/python3 bench/run_bench.py --table bench/results.json   # print the table of a results file
"""
import argparse
import datetime
import hashlib
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PY = "/usr/bin/python3"  # Debian's python3 with python3-torch (the same LibTorch as dvlinit)
FIGURES = ["train", "epoch", "latency", "infer", "gemm", "ddp", "logs", "python", "install"]
NETS = {"resalign": ("train_resalign", "configs/train_resalign.toml", "configs/pack_resalign.toml", "resalignnet"),
        "dcnet": ("train_dcnet", "configs/train_dcnet.toml", "configs/pack_dcnet.toml", "dcnet")}


def log(msg):
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def median(v):
    return statistics.median(v) if v else None


def geomean(v):
    return math.exp(sum(math.log(x) for x in v) / len(v)) if v else None


class Runner:
    def __init__(self, a):
        self.a = a
        self.bin = os.path.join(a.build_dir, "bin")
        self.work = a.work
        self.raw = []  # every measurement, in order
        self.log_dir = os.path.join(self.work, "logs")
        os.makedirs(self.log_dir, exist_ok=True)
        self.n_log = 0

    # -- processes ----------------------------------------------------------
    def run(self, cmd, threads=None, timed=False, what="", extra_env=None):
        """Runs cmd (stdout captured, stderr to a log file); with timed, under
        /usr/bin/time -v: returns (stdout, {wall_s, peak_rss_kb, user_s, sys_s})."""
        self.n_log += 1
        stem = os.path.join(self.log_dir, f"{self.n_log:03d}_{what or os.path.basename(cmd[0])}")
        env = dict(os.environ)
        if threads:
            env["OMP_NUM_THREADS"] = str(threads)
        for k, v in (extra_env or {}).items():  # None: removed from the environment
            if v is None:
                env.pop(k, None)
            else:
                env[k] = v
        full = (["/usr/bin/time", "-v", "-o", stem + ".time"] + cmd) if timed else cmd
        load1 = round(os.getloadavg()[0], 2)
        with open(stem + ".log", "w") as err:
            err.write(" ".join(cmd) + "\n")
            err.flush()
            t0 = time.perf_counter()
            p = subprocess.run(full, stdout=subprocess.PIPE, stderr=err, env=env, text=True)
            wall = time.perf_counter() - t0
        if p.returncode != 0:
            tail = open(stem + ".log").read()[-3000:]
            raise RuntimeError(f"{' '.join(cmd)} failed with exit code {p.returncode}; log {stem}.log:\n{tail}")
        t = {"wall_s": wall, "load1_before": load1}
        if timed:
            for line in open(stem + ".time"):
                k, _, v = line.strip().rpartition(": ")
                if k == "Maximum resident set size (kbytes)":
                    t["peak_rss_kb"] = int(v)
                elif k == "User time (seconds)":
                    t["user_s"] = float(v)
                elif k == "System time (seconds)":
                    t["sys_s"] = float(v)
                elif k.startswith("Elapsed (wall clock) time"):
                    parts = [float(x) for x in v.split(":")]
                    t["time_wall_s"] = sum(x * 60 ** i for i, x in enumerate(reversed(parts)))
        return p.stdout, t

    def record(self, fig, case, impl, rep, values):
        r = {**{k: v for k, v in values.items() if k != "impl"}, "figure": fig, "case": case, "impl": impl,
             "repeat": rep}
        if "impl" in values:
            r["tool_impl"] = values["impl"]
        self.raw.append(r)
        with open(os.path.join(self.work, "raw.jsonl"), "a") as f:
            f.write(json.dumps(r) + "\n")
        return r

    def b(self, tool):
        return os.path.join(self.bin, tool)


# -- data -------------------------------------------------------------------

def prepare_data(R):
    """The A-KIT folder, or 10 simulated trajectories of 400 s in its layout."""
    a = R.a
    if a.data and os.path.isdir(os.path.join(a.data, "Trajectory1")):
        return a.data, "akit"
    sim = os.path.join(R.work, "sim")
    if not os.path.isdir(os.path.join(sim, "Trajectory10")):
        log(f"no A-KIT data at {a.data!r}: simulating 10 trajectories of 400 s into {sim}")
        scen = ["straight", "lawnmower", "long_turn", "square", "dive_and_turn"]
        for i in range(1, 11):
            R.run([R.b("dvl_simulate"), "--scenario", scen[(i - 1) % 5], "--id", str(i), "--duration-s", "400",
                   "--dvl-noise-std", "0.005", "--seed", str(i), "--out", sim], what="simulate")
    return sim, "simulated"


def pack(R, data, net, draws, tag):
    """A pack of the public training split with the net's pack config (draws per
    trajectory overridden), cached in the work folder by its inputs."""
    tool_bin = R.b("dvl_pack")
    cfg = os.path.join(ROOT, NETS[net][2])
    key = hashlib.sha256(json.dumps([open(cfg).read(), data, draws, os.path.getmtime(tool_bin)]).encode()).hexdigest()
    out = os.path.join(R.work, f"{net}_{draws}draws_{key[:10]}.h5")
    if not os.path.exists(out):
        log(f"packing {net} ({tag}, {draws} draws per trajectory) -> {out}")
        R.run([tool_bin, "--config", cfg, "--data", data, "--draws-per-trajectory", str(draws), "--out", out],
              what="pack")
    import h5py
    with h5py.File(out, "r") as f:
        traj = f["meta/trajectory"][:]
    return out, int(len(traj)), int((traj != 6).sum())


def config_value(path, key, default=None):
    """A key of a TOML config ("arch.prealign" for a table's key); default when absent, if given."""
    import tomllib
    with open(os.path.join(ROOT, path), "rb") as f:
        v = tomllib.load(f)
    for part in key.split("."):
        if part not in v and default is not None:
            return default
        v = v[part]
    return v


# -- figures ----------------------------------------------------------------

def cpp_train(R, net, pk, n_train, batch, threads, frac, tag, timed=False, epochs=1):
    """samples_per_s of the first epoch (cold: allocations, thread start) and, with epochs > 1,
    steady_samples_per_s of the last."""
    tool, cfg, _, _ = NETS[net]
    out = os.path.join(R.work, "run_cpp")
    shutil.rmtree(out, ignore_errors=True)
    _, t = R.run([R.b(tool), "--config", os.path.join(ROOT, cfg), "--data", pk, "--out", out, "--epochs", str(epochs),
                  "--batch-size", str(batch), "--threads", str(threads), "--max-epoch-fraction", repr(frac)],
                 threads=threads, timed=timed, what=f"{tag}_cpp_{net}_b{batch}_t{threads}")
    lines = open(os.path.join(out, "metrics.csv")).read().strip().splitlines()
    head = lines[0].split(",")
    first, last = dict(zip(head, lines[1].split(","))), dict(zip(head, lines[-1].split(",")))
    v = {"samples_per_s": float(first["train_samples_per_s"]), "epoch_s": float(first["seconds"]),
         "samples": int(round(frac * n_train)), **t}
    if epochs > 1:
        v["steady_samples_per_s"] = float(last["train_samples_per_s"])
    return v


def py_train(R, net, pk, batch, threads, samples=None, frac=None, tag="train", timed=False, passes=1):
    cmd = [PY, os.path.join(HERE, "train_python.py"), pk, "--model", net, "--batch", str(batch),
           "--threads", str(threads)]
    if net == "resalign" and config_value(NETS["resalign"][1], "arch.prealign", False):
        cmd.append("--prealign")  # the architecture train_resalign trains with its config
    if frac is not None:
        out = os.path.join(R.work, "run_py")
        shutil.rmtree(out, ignore_errors=True)
        cmd += ["--epoch", "--fraction", repr(frac), "--out", out]
    else:
        cmd += ["--samples", str(samples), "--passes", str(passes)]
    so, t = R.run(cmd, threads=threads, timed=timed, what=f"{tag}_py_{net}_b{batch}_t{threads}")
    return {**json.loads(so.strip().splitlines()[-1]), **t}


def interleave(rep):
    """dvlinit first on even repeats, Python first on odd ones."""
    return ["dvlinit", "python"] if rep % 2 == 0 else ["python", "dvlinit"]


def fig_train(R, packs, rep, cases):
    for net, batch, threads in cases:
        pk, _, n_train = packs[("thr", net)]
        samples = min(n_train, R.a.train_samples[net])
        frac = samples / n_train
        case = f"{net}_b{batch}_t{threads}"
        for impl in interleave(rep):
            # Two passes on each side: the first as a user's first epoch, the second warm (the
            # steady state of a long training, what the GEMM fraction compares with the peak).
            v = (cpp_train(R, net, pk, n_train, batch, threads, frac, "train", epochs=2) if impl == "dvlinit"
                 else py_train(R, net, pk, batch, threads, samples=samples, passes=2))
            R.record("train", case, impl, rep, {"net": net, "batch": batch, "threads": threads, **v})
            log(f"train {case} {impl}: {v['samples_per_s']:.0f} samples/s")


def fig_epoch(R, packs, rep):
    for net in ("resalign", "dcnet"):
        pk, n, n_train = packs[("epoch", net)]
        cfg = NETS[net][1]
        frac = float(config_value(cfg, "max_epoch_fraction")) * R.a.epoch_fraction_factor
        batch = int(config_value(cfg, "batch_size"))
        threads = R.a.epoch_threads
        for impl in interleave(rep):
            v = (cpp_train(R, net, pk, n_train, batch, threads, frac, "epoch", timed=True) if impl == "dvlinit"
                 else py_train(R, net, pk, batch, threads, frac=frac, tag="epoch", timed=True))
            R.record("epoch", net, impl, rep, {"net": net, "batch": batch, "threads": threads, "windows": n,
                                                "fraction": frac, **v})
            log(f"epoch {net} {impl}: {v['wall_s']:.1f} s wall, {v['peak_rss_kb'] / 1024:.0f} MB")


def fig_latency(R, rep):
    models = os.path.join(ROOT, "models", "pretrained")
    order = interleave(rep)
    order.insert(order.index("python") + (1 if rep % 2 == 0 else 0), "python_jit")
    for impl in order:
        if impl == "dvlinit":
            so, t = R.run([R.b("bench_latency"), models, str(R.a.calls), "1"], threads=1, what="latency_cpp")
        else:
            # Eager Python, and the shipped TorchScript files run from Python (torch.jit.load).
            so, t = R.run([PY, os.path.join(HERE, "latency_python.py"), "--calls", str(R.a.calls), "--threads", "1",
                           "--models", models] + (["--jit"] if impl == "python_jit" else []), threads=1,
                          what="latency_" + ("pyjit" if impl == "python_jit" else "py"))
        v = json.loads(so.strip().splitlines()[-1])
        R.record("latency", "pipeline_t1", impl, rep, {**v, "process_wall_s": t["wall_s"],
                                                       "load1_before": t["load1_before"]})
        log(f"latency {impl}: median {v['median_us']:.0f} us, p99 {v['p99_us']:.0f} us, "
            f"batch 256 {v['batch256_windows_per_s']:.0f} windows/s")


def infer_logs(R, data):
    """100 logs of 400 s: the 10 trajectories of `data` repeated (Trajectory1..100)."""
    d = os.path.join(R.work, "infer100")
    if not os.path.isdir(os.path.join(d, "Trajectory100")):
        shutil.rmtree(d, ignore_errors=True)
        for i in range(1, 101):
            src = (i - 1) % 10 + 1
            os.makedirs(os.path.join(d, f"Trajectory{i}"))
            for kind in ("DVL", "GT"):
                shutil.copyfile(os.path.join(data, f"Trajectory{src}", f"{kind}_trajectory{src}.csv"),
                                os.path.join(d, f"Trajectory{i}", f"{kind}_trajectory{i}.csv"))
    return d


def fig_infer(R, data, rep):
    d = infer_logs(R, data)
    out = os.path.join(R.work, "infer_out")
    shutil.rmtree(out, ignore_errors=True)
    ids = ",".join(str(i) for i in range(1, 101))
    _, t = R.run([R.b("dvl_infer"), "--calib", "7", "--data", d, "--apply", ids, "--out", out],
                 timed=True, what="infer100")
    n_out = len([f for f in os.listdir(out) if f.endswith("_corrected.csv")])
    if n_out != 100:
        raise RuntimeError(f"dvl_infer wrote {n_out} corrected logs into {out}, expected 100")
    _, s = R.run([R.b("dvl_infer"), "--help"], timed=True, what="infer_help")
    R.record("infer", "100_logs_400s", "dvlinit", rep, {**t, "logs": 100, "startup_wall_s": s["wall_s"],
                                                         "startup_peak_rss_kb": s.get("peak_rss_kb")})
    log(f"infer: {t['wall_s']:.2f} s wall, {t['peak_rss_kb'] / 1024:.0f} MB peak RSS (--help alone {s['wall_s']:.2f} s)")


def prepare_logs(R):
    """1-hour logs, DVL at 4 Hz and odometry at 50 Hz: a ROS 1 bag of a simulated lawnmower
    (dvl_simulate + tests/python/make_bags.py) and an MCAP in zstd and in uncompressed chunks
    (log_bench write-mcap); the MCAP's bytes also as one zstd frame, for `zstd -d`."""
    d = os.path.join(R.work, "logs_1h")
    os.makedirs(d, exist_ok=True)
    bag = os.path.join(d, "long.bag")
    if not os.path.exists(bag):
        R.run([R.b("dvl_simulate"), "--scenario", "lawnmower", "--duration-s", "3600", "--seed", "5",
               "--out", os.path.join(d, "sim")], what="simulate_1h")
        R.run([PY, os.path.join(ROOT, "tests", "python", "make_bags.py"), os.path.join(d, "sim"), "1", bag + ".tmp",
               "--dvl-rate-hz", "4", "--ref-rate-hz", "50", "--jitter-s", "0.02"], what="make_bag")
        os.replace(bag + ".tmp", bag)
    mcap = {}
    for comp in ("zstd", "none"):
        mcap[comp] = os.path.join(d, f"mission_1h_{comp}.mcap")
        if not os.path.exists(mcap[comp]):
            R.run([R.b("log_bench"), "write-mcap", mcap[comp] + ".tmp", "1", comp], what="write_mcap")
            os.replace(mcap[comp] + ".tmp", mcap[comp])
    zst = mcap["none"] + ".zst"
    if shutil.which("zstd") and not os.path.exists(zst):
        R.run(["zstd", "-q", "-f", "-3", mcap["none"], "-o", zst], what="zstd")
    return {"bag": bag, "mcap": mcap, "zst": zst if os.path.exists(zst) else None}


def fig_logs(R, logs, rep):
    bag = logs["bag"]
    mb = os.path.getsize(bag) / 1e6
    for impl in interleave(rep):
        if impl == "dvlinit":
            so, t = R.run([R.b("log_bench"), "read", bag, "/dvl/twist", "/nav/odom"], what="bag_read")
            got = json.loads(so)
            R.record("logs", "bag_1h", "dvlinit", rep, {"wall_s": t["wall_s"], "read_s": got["read_s"], "mb": mb,
                                                        "messages": got["dvl_messages"] + got["ref_messages"],
                                                        "load1_before": t["load1_before"]})
            out = os.path.join(R.work, "logs_1h", "infer_out")
            _, ti = R.run([R.b("dvl_infer"), "--method", "baseline", "--calib", bag, "--out", out, "--threads", "1"],
                          what="bag_infer")
            _, th = R.run([R.b("dvl_infer"), "--help"], what="infer_help")
            R.record("logs", "bag_1h_dvl_infer", "dvlinit", rep, {"wall_s": ti["wall_s"], "startup_wall_s": th["wall_s"]})
        else:
            so, t = R.run([PY, os.path.join(HERE, "bag_read.py"), bag], what="bag_read_py")
            got = json.loads(so)
            R.record("logs", "bag_1h", "python", rep, {"wall_s": t["wall_s"], "read_s": got["read_s"], "mb": mb,
                                                       "messages": got["messages"], "load1_before": t["load1_before"]})
    for comp, f in logs["mcap"].items():
        mb = os.path.getsize(f) / 1e6
        R.run(["sh", "-c", 'cat "$0" > /dev/null', f], what="warm")  # the page cache, for both sides
        for impl in interleave(rep):
            if impl == "dvlinit":
                _, t = R.run([R.b("log_bench"), "read", f, "/dvl/twist", "/odom"], what=f"mcap_{comp}")
            else:
                _, t = R.run(["sh", "-c", 'cat "$0" > /dev/null', f], what="cat")
            R.record("logs", f"mcap_1h_{comp}", "dvlinit" if impl == "dvlinit" else "cat", rep,
                     {"wall_s": t["wall_s"], "mb": mb, "mb_per_s": mb / t["wall_s"]})
        if comp == "zstd" and logs["zst"]:
            _, t = R.run(["sh", "-c", 'zstd -q -d -c "$0" > /dev/null', logs["zst"]], what="zstd_d")
            R.record("logs", "mcap_1h_zstd", "zstd_cli", rep, {"wall_s": t["wall_s"], "mb": mb, "mb_per_s": mb / t["wall_s"]})
    log(f"logs: repeat {rep + 1} done")


def fig_install(R, logs, rep):
    """Figure 9: dvl_infer --method full on the 1-hour bag (calibration log and applied log), with
    --install auto (the terms of both logs estimated, with the search for jumps) over without it,
    side by side, 1 thread."""
    bag = logs["bag"]
    order = ["none", "auto"] if rep % 2 == 0 else ["auto", "none"]
    for mode in order:
        out = os.path.join(R.work, "logs_1h", f"install_{mode}")
        _, t = R.run([R.b("dvl_infer"), "--method", "full", "--calib", bag, "--apply", bag, "--install", mode,
                      "--out", out, "--threads", "1"], threads=1, what=f"install_{mode}")
        R.record("install", "bag_1h_full", mode, rep, {"wall_s": t["wall_s"], "load1_before": t["load1_before"]})
    log(f"install: repeat {rep + 1} done")


PY_METHODS = "baseline,physics,full"


def fig_python(R, rep):
    """Figure 8: dvlinit.initialize from Python against the same library call from C++
    (bench_initialize), on the same 25 s window of an A-KIT trajectory, 1 thread, per method."""
    log_dir = os.path.join(R.a.data, "Trajectory7")
    if not os.path.isdir(log_dir):
        raise RuntimeError(f"figure python: needs the A-KIT data ({log_dir} is not a folder; --data)")
    env = {"PYTHONPATH": os.path.join(R.a.build_dir, "python")}
    calls = str(R.a.calls)
    for impl in interleave(rep):
        if impl == "dvlinit":
            so, t = R.run([R.b("bench_initialize"), log_dir, calls, "1", PY_METHODS], threads=1, what="init_cpp")
        else:
            so, t = R.run([PY, os.path.join(HERE, "initialize_python.py"), log_dir, calls, "1", PY_METHODS],
                          threads=1, what="init_py", extra_env=env)
        v = json.loads(so.strip().splitlines()[-1])
        for m, r in v["methods"].items():
            R.record("python", f"initialize_{m}", impl, rep, {**r, "load1_before": t["load1_before"]})
        log(f"initialize {impl}: " + ", ".join(f"{m} {r['median_us']:.0f} us" for m, r in v["methods"].items()))


def fig_gemm(R, rep):
    for impl in interleave(rep):
        if impl == "dvlinit":
            so, t = R.run([R.b("bench_gemm"), "1024", "1,2", str(R.a.gemm_blocks)], what="gemm_cpp")
        else:
            so, t = R.run([PY, os.path.join(HERE, "gemm_python.py"), "--n", "1024", "--threads", "1,2",
                           "--blocks", str(R.a.gemm_blocks)], what="gemm_py")
        for line in so.strip().splitlines():
            v = json.loads(line)
            R.record("gemm", f"mm1024_t{v['threads']}", impl, rep, {**v, "load1_before": t["load1_before"]})
            log(f"gemm {impl} {v['threads']} threads: best {v['gflops_best']:.1f} GFLOP/s")
    # An OPENBLAS_CORETYPE in the environment (this machine sets Haswell: AVX2 kernels) caps the
    # peak above; without it OpenBLAS picks its kernels for the CPU (AVX-512 here): what the
    # hardware can do, for reference.
    if os.environ.get("OPENBLAS_CORETYPE"):
        so, t = R.run([R.b("bench_gemm"), "1024", "1,2", str(R.a.gemm_blocks)], what="gemm_cpp_autodetect",
                      extra_env={"OPENBLAS_CORETYPE": None})
        for line in so.strip().splitlines():
            v = json.loads(line)
            R.record("gemm", f"mm1024_t{v['threads']}_autodetect", "dvlinit", rep,
                     {**v, "load1_before": t["load1_before"]})
            log(f"gemm dvlinit, OPENBLAS_CORETYPE unset, {v['threads']} threads: best {v['gflops_best']:.1f} GFLOP/s")


def free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ddp_train(R, net, pk, batch, frac, ranks, tag, extra=()):
    """Two passes of train_* on `ranks` processes x 1 thread (torchrun when ranks > 1); the
    global samples/s of each pass and the all-reduce's share of the warm pass (rank 0)."""
    tool, cfg, _, _ = NETS[net]
    out = os.path.join(R.work, "run_ddp")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [R.b(tool), "--config", os.path.join(ROOT, cfg), "--data", pk, "--out", out, "--epochs", "2",
           "--batch-size", str(batch), "--threads", "1", "--max-epoch-fraction", repr(frac), *extra]
    if ranks > 1:
        cmd = [PY, "-m", "torch.distributed.run", "--no_python", "--nproc_per_node", str(ranks), "--master_port",
               str(free_port()), "-r", "1", "-t", "1", "--log_dir", os.path.join(R.log_dir, f"torchrun_{R.n_log + 1}"),
               *cmd]
    _, t = R.run(cmd, threads=1, what=f"ddp_{tag}_{net}_b{batch}")
    lines = open(os.path.join(out, "metrics.csv")).read().strip().splitlines()
    head = lines[0].split(",")
    first, last = dict(zip(head, lines[1].split(","))), dict(zip(head, lines[-1].split(",")))
    return {"samples_per_s": float(first["train_samples_per_s"]),
            "steady_samples_per_s": float(last["train_samples_per_s"]),
            "allreduce_share": float(last.get("allreduce_share", 0)),
            "world_size": int(last.get("world_size", 1)), **t}


def fig_ddp(R, packs, rep, cases):
    """Figure 6: 1 rank x 1 thread, then 2 ranks x 1 thread at the same per-rank batch and the
    same steps per rank (twice the windows per epoch): the defaults (the gradients summed in
    shared memory, overlapped with backward), through Gloo's loopback TCP instead, and after
    the backward pass; the order rotates every repeat."""
    for net, batch in cases:
        pk, _, n_train = packs[("thr", net)]
        per_rank = (n_train // 2) // batch * batch  # two ranks' worth must fit in the pack
        runs = [("single", 1, ()), ("ddp", 2, ()), ("ddp_gloo", 2, ("--dist-shared-memory=false",)),
                ("ddp_no_overlap", 2, ("--dist-overlap=false",))]
        k = rep % len(runs)
        for impl, ranks, extra in runs[k:] + runs[:k]:
            frac = ranks * per_rank / n_train
            v = ddp_train(R, net, pk, batch, frac, ranks, impl, extra)
            R.record("ddp", f"{net}_b{batch}", impl, rep, {"net": net, "batch": batch, "threads": 1,
                                                           "ranks": ranks, "samples_per_rank": per_rank, **v})
            log(f"ddp {net} b{batch} {impl}: {v['steady_samples_per_s']:.0f} samples/s (warm pass, global), "
                f"all-reduce {100 * v['allreduce_share']:.1f} % of the step")


def flop_counts(R):
    so, _ = R.run([R.b("bench_flops"), "25"], what="flops_cpp")
    cpp = json.loads(so)
    so, _ = R.run([PY, os.path.join(HERE, "flops_python.py"), "--window", "25"], what="flops_py")
    py = json.loads(so)
    check = {}
    for net in ("resalignnet", "dcnet"):
        c, p = cpp[net], py[net]
        same_layers = [l["flops"] for l in c["layers"]] == [l["flops"] for l in p["layers"]]
        check[net] = {"cpp_forward_flops": c["forward_flops"], "python_forward_flops": p["forward_flops"],
                      "layers": len(c["layers"]), "per_layer_match": same_layers,
                      "parameters_match": c["parameters"] == p["parameters"],
                      "uncounted_elementwise_fraction": p["uncounted_elementwise"] / p["forward_flops"]}
    # The GFLOP/s fractions divide by these counts: a mismatch means one side counts another
    # network, and every figure built on it would be wrong, so the run stops.
    bad = [f"{net}: C++ {v['cpp_forward_flops']} FLOPs, Python {v['python_forward_flops']}"
           + ("" if v["per_layer_match"] else " (per-layer counts differ)")
           + ("" if v["parameters_match"] else " (parameter counts differ)")
           for net, v in check.items()
           if v["cpp_forward_flops"] != v["python_forward_flops"] or not v["per_layer_match"]
           or not v["parameters_match"]]
    if bad:
        sys.exit("bench: bench_flops and flops_python.py count different networks: " + "; ".join(bad))
    return cpp, check


# -- summary ----------------------------------------------------------------

def pairs(raw, fig, case, key, a="dvlinit", b="python"):
    """Per-repeat (a, b) values of key (default: dvlinit, python)."""
    out = {}
    for r in raw:
        if r["figure"] == fig and r["case"] == case and key in r:
            out.setdefault(r["repeat"], {})[r["impl"]] = r[key]
    return [(v.get(a), v.get(b)) for _, v in sorted(out.items())]


def side(raw, fig, case, impl, key):
    return [r[key] for r in raw if r["figure"] == fig and r["case"] == case and r["impl"] == impl and key in r]


def max_load(raw, fig, case):
    v = [r["load1_before"] for r in raw if r["figure"] == fig and r["case"] == case and "load1_before" in r]
    return max(v) if v else None


def summarise(raw, flops):
    s = {}
    # GEMM peak per thread count (best block of each run, median over repeats).
    gemm = {}
    for t in (1, 2):
        c = f"mm1024_t{t}"
        gemm[t] = {"dvlinit_gflops": median(side(raw, "gemm", c, "dvlinit", "gflops_best")),
                   "python_gflops": median(side(raw, "gemm", c, "python", "gflops_best")),
                   "dvlinit_gflops_median_block": median(side(raw, "gemm", c, "dvlinit", "gflops_median")),
                   "autodetect_gflops": median(side(raw, "gemm", c + "_autodetect", "dvlinit", "gflops_best"))}
    if any(g["dvlinit_gflops"] for g in gemm.values()):
        s["gemm_peak"] = {f"threads_{t}": g for t, g in gemm.items()}
    # FLOPs per window each side executes: Python's Conv1d multiplies the padding too
    # ("forward_flops"); dvlinit's short convolutions do not ("forward_flops_executed").
    fwd = {"resalign": flops["resalignnet"]["forward_flops"], "dcnet": flops["dcnet"]["forward_flops"]} if flops else {}
    fwd_dvl = ({"resalign": flops["resalignnet"].get("forward_flops_executed", fwd["resalign"]),
                "dcnet": flops["dcnet"].get("forward_flops_executed", fwd["dcnet"])} if flops else {})

    # Figure 1.
    train = []
    order = {"resalign": 0, "dcnet": 1}
    cases = {(r["net"], r["batch"], r["threads"]): r["case"] for r in raw if r["figure"] == "train"}
    for key in sorted(cases, key=lambda k: (order.get(k[0], 9), k[1], k[2])):
        case = cases[key]
        rows = [r for r in raw if r["figure"] == "train" and r["case"] == case]
        net, batch, threads = rows[0]["net"], rows[0]["batch"], rows[0]["threads"]
        p = [(c, q) for c, q in pairs(raw, "train", case, "samples_per_s") if c and q]
        e = {"net": net, "batch": batch, "threads": threads,
             "dvlinit_samples_per_s": median([c for c, _ in p]), "python_samples_per_s": median([q for _, q in p]),
             "ratio_vs_python": median([c / q for c, q in p]), "repeats": len(p),
             "samples": rows[0]["samples"], "max_load1": max_load(raw, "train", case),
             "dvlinit_runs": [c for c, _ in p], "python_runs": [q for _, q in p]}
        ps = [(c, q) for c, q in pairs(raw, "train", case, "steady_samples_per_s") if c and q]
        if ps:
            e["dvlinit_steady_samples_per_s"] = median([c for c, _ in ps])
            e["python_steady_samples_per_s"] = median([q for _, q in ps])
            e["steady_ratio_vs_python"] = median([c / q for c, q in ps])
        if fwd and gemm.get(threads, {}).get("dvlinit_gflops"):
            # Against a peak that is the best of warm runs, the training rate of the warm pass.
            def gflops(samples_per_s, forward_flops):  # training: 3 x the forward FLOPs per window
                return samples_per_s * 3 * forward_flops / 1e9
            peak = gemm[threads]["dvlinit_gflops"]
            rate_c = e.get("dvlinit_steady_samples_per_s", e["dvlinit_samples_per_s"])
            rate_p = e.get("python_steady_samples_per_s", e["python_samples_per_s"])
            e["dvlinit_gflops"] = gflops(rate_c, fwd_dvl[net])
            e["python_gflops"] = gflops(rate_p, fwd[net])
            e["dvlinit_gemm_fraction"] = e["dvlinit_gflops"] / peak
            e["python_gemm_fraction"] = e["python_gflops"] / peak
            e["dvlinit_gemm_fraction_first_pass"] = gflops(e["dvlinit_samples_per_s"], fwd_dvl[net]) / peak
            if gemm[threads].get("autodetect_gflops"):
                e["dvlinit_autodetect_peak_fraction"] = e["dvlinit_gflops"] / gemm[threads]["autodetect_gflops"]
        train.append(e)
    if train:
        s["train"] = train
        b64 = [e["ratio_vs_python"] for e in train if e["batch"] == 64]
        b256 = [e["ratio_vs_python"] for e in train if e["batch"] == 256]
        if b64:
            s["train_ratio_vs_python_b64"] = geomean(b64)
            s["train_ratio_vs_python_b64_min"] = min(b64)
        if b256:
            s["train_ratio_vs_python_b256"] = geomean(b256)
            s["train_ratio_vs_python_b256_min"] = min(b256)
        head = [e for e in train if e["net"] == "resalign" and e["batch"] == 256 and "dvlinit_gemm_fraction" in e]
        head.sort(key=lambda e: -e["threads"])
        if head:
            s["train_gemm_fraction_b256"] = head[0]["dvlinit_gemm_fraction"]
            s["train_gemm_fraction_b256_threads"] = head[0]["threads"]
            for e in head:
                s[f"train_gemm_fraction_b256_t{e['threads']}"] = e["dvlinit_gemm_fraction"]
                s[f"train_gemm_fraction_b256_first_pass_t{e['threads']}"] = e["dvlinit_gemm_fraction_first_pass"]
            if "dvlinit_autodetect_peak_fraction" in head[0]:
                s["train_autodetect_peak_fraction_b256"] = head[0]["dvlinit_autodetect_peak_fraction"]

    # Figure 2.
    epoch = []
    for net in ("resalign", "dcnet"):
        p = [(c, q) for c, q in pairs(raw, "epoch", net, "wall_s") if c and q]
        if not p:
            continue
        rows = [r for r in raw if r["figure"] == "epoch" and r["case"] == net]
        e = {"net": net, "batch": rows[0]["batch"], "threads": rows[0]["threads"], "windows": rows[0]["windows"],
             "fraction": rows[0]["fraction"], "samples": rows[0]["samples"],
             "dvlinit_wall_s": median([c for c, _ in p]), "python_wall_s": median([q for _, q in p]),
             "ratio_vs_python": median([q / c for c, q in p]), "repeats": len(p),
             "max_load1": max_load(raw, "epoch", net),
             "dvlinit_runs": [c for c, _ in p], "python_runs": [q for _, q in p],
             "dvlinit_peak_rss_mb": median(side(raw, "epoch", net, "dvlinit", "peak_rss_kb")) / 1024,
             "python_peak_rss_mb": median(side(raw, "epoch", net, "python", "peak_rss_kb")) / 1024,
             "dvlinit_train_samples_per_s": median(side(raw, "epoch", net, "dvlinit", "samples_per_s")),
             "python_train_samples_per_s": median(side(raw, "epoch", net, "python", "samples_per_s")),
             "python_load_s": median(side(raw, "epoch", net, "python", "load_s"))}
        epoch.append(e)
    if epoch:
        s["epoch"] = epoch
        s["epoch_ratio_vs_python"] = geomean([e["ratio_vs_python"] for e in epoch])
        for e in epoch:
            s[f"epoch_ratio_vs_python_{e['net']}"] = e["ratio_vs_python"]

    # Figure 3.
    p = [(c, q) for c, q in pairs(raw, "latency", "pipeline_t1", "median_us") if c and q]
    if p:
        lat = {"threads": 1, "batch": 1,
               "calls": side(raw, "latency", "pipeline_t1", "dvlinit", "calls")[0],
               "dvlinit_median_us": median([c for c, _ in p]), "python_median_us": median([q for _, q in p]),
               "dvlinit_p99_us": median(side(raw, "latency", "pipeline_t1", "dvlinit", "p99_us")),
               "python_p99_us": median(side(raw, "latency", "pipeline_t1", "python", "p99_us")),
               "ratio_vs_python": median([q / c for c, q in p]), "repeats": len(p),
               "max_load1": max_load(raw, "latency", "pipeline_t1"),
               "dvlinit_runs": [c for c, _ in p], "python_runs": [q for _, q in p]}
        pb = [(c, q) for c, q in pairs(raw, "latency", "pipeline_t1", "batch256_windows_per_s") if c and q]
        lat["dvlinit_batch256_windows_per_s"] = median([c for c, _ in pb])
        lat["python_batch256_windows_per_s"] = median([q for _, q in pb])
        lat["batch256_ratio_vs_python"] = median([c / q for c, q in pb])
        lat["python_max_abs_diff_vs_torchscript"] = max(side(raw, "latency", "pipeline_t1", "python",
                                                             "max_abs_diff_vs_torchscript"))
        if fwd and gemm.get(1, {}).get("dvlinit_gflops"):
            lat["dvlinit_batch256_gflops"] = (lat["dvlinit_batch256_windows_per_s"] *
                                              (fwd_dvl["resalign"] + fwd_dvl["dcnet"]) / 1e9)
            lat["python_batch256_gflops"] = lat["python_batch256_windows_per_s"] * (fwd["resalign"] + fwd["dcnet"]) / 1e9
            lat["dvlinit_batch256_gemm_fraction"] = lat["dvlinit_batch256_gflops"] / gemm[1]["dvlinit_gflops"]
            lat["python_batch256_gemm_fraction"] = lat["python_batch256_gflops"] / gemm[1]["dvlinit_gflops"]
            s["infer_gemm_fraction_b256"] = lat["dvlinit_batch256_gemm_fraction"]
        pj = [(c, q) for c, q in pairs(raw, "latency", "pipeline_t1", "median_us", "dvlinit", "python_jit") if c and q]
        if pj:
            lat["python_jit_median_us"] = median([q for _, q in pj])
            lat["python_jit_p99_us"] = median(side(raw, "latency", "pipeline_t1", "python_jit", "p99_us"))
            lat["ratio_vs_python_jit"] = median([q / c for c, q in pj])
            lat["python_jit_runs"] = [q for _, q in pj]
            pjb = [(c, q) for c, q in pairs(raw, "latency", "pipeline_t1", "batch256_windows_per_s", "dvlinit",
                                            "python_jit") if c and q]
            lat["python_jit_batch256_windows_per_s"] = median([q for _, q in pjb])
            lat["batch256_ratio_vs_python_jit"] = median([c / q for c, q in pjb])
            s["latency_ratio_vs_python_jit"] = lat["ratio_vs_python_jit"]
        s["latency"] = lat
        s["latency_ratio_vs_python"] = lat["ratio_vs_python"]
        s["latency_p99_ratio_vs_python"] = lat["python_p99_us"] / lat["dvlinit_p99_us"]
        s["batch256_ratio_vs_python"] = lat["batch256_ratio_vs_python"]

    # Figure 4.
    w = side(raw, "infer", "100_logs_400s", "dvlinit", "wall_s")
    if w:
        inf = {"logs": 100, "log_s": 400, "wall_s": median(w), "max_load1": max_load(raw, "infer", "100_logs_400s"),
               "peak_rss_mb": median(side(raw, "infer", "100_logs_400s", "dvlinit", "peak_rss_kb")) / 1024,
               "user_s": median(side(raw, "infer", "100_logs_400s", "dvlinit", "user_s")),
               "sys_s": median(side(raw, "infer", "100_logs_400s", "dvlinit", "sys_s")),
               "startup_wall_s": median(side(raw, "infer", "100_logs_400s", "dvlinit", "startup_wall_s")),
               "repeats": len(w)}
        s["infer"] = inf
        s["infer_wall_s"] = inf["wall_s"]
        s["infer_peak_rss_mb"] = inf["peak_rss_mb"]

    # Figure 6.
    ddp = []
    for case in sorted({r["case"] for r in raw if r["figure"] == "ddp"},
                       key=lambda c: (c.split("_b")[0] != "resalign", int(c.split("_b")[1]))):
        rows = [r for r in raw if r["figure"] == "ddp" and r["case"] == case]
        e = {"net": rows[0]["net"], "batch_per_rank": rows[0]["batch"], "threads_per_rank": 1,
             "samples_per_rank": rows[0]["samples_per_rank"], "max_load1": max_load(raw, "ddp", case)}
        for impl, name in (("ddp", ""), ("ddp_gloo", "_gloo"), ("ddp_no_overlap", "_no_overlap")):
            for key, suffix in (("steady_samples_per_s", ""), ("samples_per_s", "_first_pass")):
                p = [(d, q) for d, q in pairs(raw, "ddp", case, key, impl, "single") if d and q]
                if not p:
                    continue
                e[f"scaling_efficiency{name}{suffix}"] = median([d / (2 * q) for d, q in p])
                e[f"{impl}_samples_per_s{suffix}"] = median([d for d, _ in p])
                e[f"single_samples_per_s{suffix}"] = median([q for _, q in p])
                if not suffix:
                    e[f"scaling_efficiency{name}_runs"] = [d / (2 * q) for d, q in p]
            share = side(raw, "ddp", case, impl, "allreduce_share")
            if share:
                e[f"allreduce_share{name}"] = median(share)
        ddp.append(e)
    if ddp:
        s["ddp"] = ddp
        head = [e for e in ddp if e["net"] == "resalign" and e["batch_per_rank"] == 64 and "scaling_efficiency" in e]
        if head:
            s["ddp_scaling_efficiency_2proc"] = head[0]["scaling_efficiency"]
            s["ddp_allreduce_share_2proc"] = head[0].get("allreduce_share")
            for name in ("_gloo", "_no_overlap"):
                if "scaling_efficiency" + name in head[0]:
                    s["ddp_scaling_efficiency_2proc" + name] = head[0]["scaling_efficiency" + name]
                    s["ddp_allreduce_share_2proc" + name] = head[0].get("allreduce_share" + name)

    # Figure 7.
    p = [(c, q) for c, q in pairs(raw, "logs", "bag_1h", "wall_s") if c and q]
    if p:
        lg = {"bag_mb": side(raw, "logs", "bag_1h", "dvlinit", "mb")[0],
              "bag_messages": side(raw, "logs", "bag_1h", "dvlinit", "messages")[0],
              "bag_dvlinit_wall_s": median([c for c, _ in p]),
              "bag_python_read_s": median(side(raw, "logs", "bag_1h", "python", "read_s")),
              "bag_ratio_vs_python": median([py_read / c for (c, _), py_read in
                                             zip(p, side(raw, "logs", "bag_1h", "python", "read_s"))]),
              "bag_dvl_infer_wall_s": median(side(raw, "logs", "bag_1h_dvl_infer", "dvlinit", "wall_s")),
              "dvl_infer_startup_wall_s": median(side(raw, "logs", "bag_1h_dvl_infer", "dvlinit", "startup_wall_s")),
              "repeats": len(p), "max_load1": max_load(raw, "logs", "bag_1h")}
        for comp in ("zstd", "none"):
            case = f"mcap_1h_{comp}"
            q = [(c, k) for c, k in pairs(raw, "logs", case, "wall_s", "dvlinit", "cat") if c and k]
            if not q:
                continue
            lg[f"mcap_{comp}_mb"] = side(raw, "logs", case, "dvlinit", "mb")[0]
            lg[f"mcap_{comp}_reader_mb_per_s"] = median(side(raw, "logs", case, "dvlinit", "mb_per_s"))
            lg[f"mcap_{comp}_cat_mb_per_s"] = median(side(raw, "logs", case, "cat", "mb_per_s"))
            lg[f"mcap_{comp}_fraction_of_cat"] = median([k / c for c, k in q])
            z = [(k, zc) for k, zc in pairs(raw, "logs", case, "wall_s", "cat", "zstd_cli") if k and zc]
            if z:
                lg[f"mcap_{comp}_zstd_cli_mb_per_s"] = median(side(raw, "logs", case, "zstd_cli", "mb_per_s"))
                lg[f"mcap_{comp}_zstd_cli_fraction_of_cat"] = median([k / zc for k, zc in z])
        s["logs"] = lg
        s["bag_read_ratio_vs_python"] = lg["bag_ratio_vs_python"]
        for comp in ("zstd", "none"):
            if f"mcap_{comp}_fraction_of_cat" in lg:
                s[f"mcap_{comp}_read_fraction_of_cat"] = lg[f"mcap_{comp}_fraction_of_cat"]
    # Figure 8.
    pyf = {}
    for m in PY_METHODS.split(","):
        p = [(c, q) for c, q in pairs(raw, "python", f"initialize_{m}", "median_us") if c and q]
        if p:
            pyf[m] = {"cpp_median_us": median([c for c, _ in p]), "python_median_us": median([q for _, q in p]),
                      "python_over_cpp": median([q / c for c, q in p]), "repeats": len(p),
                      "max_load1": max_load(raw, "python", f"initialize_{m}")}
    if pyf:
        s["python"] = pyf
        s["python_initialize_ratio_full"] = pyf.get("full", {}).get("python_over_cpp")
    # Figure 9.
    p = [(a, n) for a, n in pairs(raw, "install", "bag_1h_full", "wall_s", "auto", "none") if a and n]
    if p:
        s["install"] = {"auto_wall_s": median([a for a, _ in p]), "none_wall_s": median([n for _, n in p]),
                        "auto_over_none": median([a / n for a, n in p]), "repeats": len(p),
                        "max_load1": max_load(raw, "install", "bag_1h_full")}
        s["install_auto_ratio"] = s["install"]["auto_over_none"]
    return s


DEFINITIONS = {
    "bag_read_ratio_vs_python": "a 1-hour ROS 1 bag (DVL 4 Hz, odometry 50 Hz): Python rosbag's read_messages loop "
                                "over both topics (interpreter start and import not included) / the whole "
                                "`log_bench read` process (read_log into the tools' streams), median of the "
                                "paired ratios; target >= 5",
    "mcap_zstd_read_fraction_of_cat": "a 1-hour MCAP in 1 MiB zstd chunks: the file's bytes per second through "
                                      "the whole `log_bench read` process (decompression, CRCs, CDR, streams) / "
                                      "through `cat FILE > /dev/null`, the file in the page cache, median of the "
                                      "paired ratios; target >= 0.25. figures.logs.mcap_zstd_zstd_cli_fraction_of_cat: "
                                      "the same for `zstd -d -c` of the same bytes as one frame (decompression alone)",
    "mcap_none_read_fraction_of_cat": "the same MCAP in uncompressed chunks",
    "python_initialize_ratio_full": "dvlinit.initialize(method='full') from Python (array checks, the call, the "
                                    "dict with numpy arrays) / the same library call from C++ "
                                    "(pipeline::initialize_window_json, bench_initialize), one "
                                    "25 s window of A-KIT trajectory 7, 1 thread, median per call, median of the "
                                    "paired ratios; target <= 1.1. figures.python has baseline and physics too",
    "latency_ratio_vs_python": "Python eager median / dvlinit TorchScript median, single window through ResAlignNet "
                               "+ DCNet (batch 1, 1 thread), median over repeats of the paired ratio",
    "train_ratio_vs_python_b64": "dvlinit / Python training samples/s at batch 64: geometric mean over "
                                 "{ResAlignNet, DCNet} x {1, 2 threads} of the per-case median paired ratio",
    "train_gemm_fraction_b256": "ResAlignNet training at batch 256 (train_gemm_fraction_b256_threads threads): "
                                "dvlinit samples/s of the warm (second) pass x 3 x the forward FLOPs per window dvlinit executes (no "
                                "multiplications by the padding of its short convolutions; flops.*.forward_flops_executed) "
                                "/ torch::mm 1024^2 float32 peak at the same thread count; Python's fractions use "
                                "the FLOPs its Conv1d executes (flops.*.forward_flops)",
    "infer_peak_rss_mb": "peak RSS (MiB) of dvl_infer initializing from trajectory 7 and correcting 100 logs of 400 s",
    "epoch_ratio_vs_python": "Python / dvlinit wall time of one training epoch as a whole process (read pack, "
                             "train, validate, checkpoint, export); geometric mean over the two networks",
    "train_autodetect_peak_fraction_b256": "train_gemm_fraction_b256 against the GEMM peak with OPENBLAS_CORETYPE "
                                           "removed from the environment (OpenBLAS's own kernel choice, AVX-512 on "
                                           "this CPU; the environment's Haswell setting, which both sides run "
                                           "with, gives AVX2 kernels)",
    "train_gemm_fraction_b256_t1": "the same at 1 thread (against the 1-thread GEMM peak); _t2 at 2 threads",
    "train_gemm_fraction_b256_first_pass_t1": "the same with the samples/s of the first pass (a cold start: the first "
                                              "steps allocate, fault memory in and start threads; the measure of "
                                              "suite runs before 2026-12-15); _t2 at 2 threads",
    "max_load1": "figures.*.max_load1: the highest 1-minute load average seen before a run of the case (busy when "
                 "above the number of cores)",
    "infer_gemm_fraction_b256": "batch-256 windows/s through both networks (1 thread) x the forward FLOPs "
                                "dvlinit executes / 1-thread GEMM peak",
    "latency_ratio_vs_python_jit": "Python median with the shipped TorchScript files (torch.jit.load, eval, "
                                   "inference mode) / dvlinit median, the same pipeline and window as "
                                   "latency_ratio_vs_python, median over repeats of the paired ratio",
    "ddp_scaling_efficiency_2proc": "ResAlignNet training, warm pass: global samples/s of 2 ranks x 1 thread "
                                    "(torchrun, Gloo on loopback, the gradients summed in shared memory, batch 64 "
                                    "per rank, all-reduce overlapped with backward) / (2 x the samples/s of one rank x 1 thread at batch 64, alone on "
                                    "the machine), median over repeats of the paired ratio; target >= 0.8",
    "ddp_allreduce_share_2proc": "the fraction of rank 0's training time spent waiting for the gradient "
                                 "all-reduce after the backward pass (what the overlap did not hide), warm pass",
    "ddp_scaling_efficiency_2proc_no_overlap": "the same with every bucket all-reduced after the backward pass "
                                               "(--dist-overlap=false)",
    "ddp_scaling_efficiency_2proc_gloo": "the same with the gradients all-reduced by Gloo over loopback TCP "
                                         "(--dist-shared-memory=false), as between machines",
}


def fmt(v, nd=0):
    return "-" if v is None else f"{v:,.{nd}f}"


def table(res):
    s = {**res, **res.get("figures", {})}
    lines = [f"| # | figure ({res.get('mode', '?')} run, median of {res.get('repeats', '?')}) | dvlinit | Python PyTorch | "
             "ratio: median of the paired ratios (> 1: dvlinit faster) |", "|---|---|---|---|---|"]
    for e in s.get("train", []):
        name = "ResAlignNet" if e["net"] == "resalign" else "DCNet"
        warm = (f"; warm pass {fmt(e['dvlinit_steady_samples_per_s'])} / {fmt(e['python_steady_samples_per_s'])}, "
                f"ratio {e['steady_ratio_vs_python']:.2f}" if "steady_ratio_vs_python" in e else "")
        lines.append(f"| 1 | training {name}, batch {e['batch']}, {e['threads']} thread{'s' if e['threads'] > 1 else ''} "
                     f"(samples/s of the first pass{warm}) | {fmt(e['dvlinit_samples_per_s'])} | "
                     f"{fmt(e['python_samples_per_s'])} | {e['ratio_vs_python']:.2f} |")
    for e in s.get("epoch", []):
        name = "ResAlignNet" if e["net"] == "resalign" else "DCNet"
        lines.append(f"| 2 | one epoch {name} ({e['samples']:,} of {e['windows']:,} windows, batch {e['batch']}, "
                     f"{e['threads']} threads), wall s, peak RSS | {e['dvlinit_wall_s']:.1f} s, "
                     f"{e['dvlinit_peak_rss_mb']:.0f} MB | {e['python_wall_s']:.1f} s, {e['python_peak_rss_mb']:.0f} MB | "
                     f"{e['ratio_vs_python']:.2f} |")
    if "latency" in s:
        l = s["latency"]
        lines.append(f"| 3 | single-window latency, both networks, batch 1, 1 thread (median / p99 over "
                     f"{l['calls']} calls) | {l['dvlinit_median_us'] / 1000:.2f} / {l['dvlinit_p99_us'] / 1000:.2f} ms | "
                     f"{l['python_median_us'] / 1000:.2f} / {l['python_p99_us'] / 1000:.2f} ms | "
                     f"{l['ratio_vs_python']:.2f} |")
        lines.append(f"| 3 | batch-256 throughput, both networks, 1 thread (windows/s) | "
                     f"{fmt(l['dvlinit_batch256_windows_per_s'])} | {fmt(l['python_batch256_windows_per_s'])} | "
                     f"{l['batch256_ratio_vs_python']:.2f} |")
        if "ratio_vs_python_jit" in l:
            lines.append(f"| 3 | the same latency against Python running the TorchScript files (torch.jit.load), "
                         f"median / p99 | {l['dvlinit_median_us'] / 1000:.2f} / {l['dvlinit_p99_us'] / 1000:.2f} ms | "
                         f"{l['python_jit_median_us'] / 1000:.2f} / {l['python_jit_p99_us'] / 1000:.2f} ms | "
                         f"{l['ratio_vs_python_jit']:.2f} |")
    if "infer" in s:
        i = s["infer"]
        lines.append(f"| 4 | `dvl_infer` on 100 logs of 400 s: wall, peak RSS | {i['wall_s']:.2f} s, "
                     f"{i['peak_rss_mb']:.0f} MB (startup alone {i['startup_wall_s']:.2f} s) | - | - |")
    if "gemm_peak" in s:
        g = s["gemm_peak"]
        lines.append(f"| 5 | GEMM peak, torch.mm 1024^2 float32, 1 / 2 threads (GFLOP/s) | "
                     f"{fmt(g['threads_1']['dvlinit_gflops'], 1)} / {fmt(g['threads_2']['dvlinit_gflops'], 1)} | "
                     f"{fmt(g['threads_1']['python_gflops'], 1)} / {fmt(g['threads_2']['python_gflops'], 1)} | - |")
        if g["threads_1"].get("autodetect_gflops"):
            lines.append(f"| 5 | GEMM peak, OPENBLAS_CORETYPE unset (OpenBLAS's own kernels), 1 / 2 threads "
                         f"(GFLOP/s) | {fmt(g['threads_1']['autodetect_gflops'], 1)} / "
                         f"{fmt(g['threads_2'].get('autodetect_gflops'), 1)} | - | - |")
        for e in s.get("train", []):
            if "dvlinit_gemm_fraction" in e and e["batch"] == 256:
                name = "ResAlignNet" if e["net"] == "resalign" else "DCNet"
                lines.append(f"| 5 | training {name}, batch 256, {e['threads']} thread{'s' if e['threads'] > 1 else ''}, "
                             f"warm pass: GFLOP/s, fraction of GEMM peak (first pass: "
                             f"{100 * e['dvlinit_gemm_fraction_first_pass']:.1f} %) | {e['dvlinit_gflops']:.2f}, "
                             f"{100 * e['dvlinit_gemm_fraction']:.1f} % | {e['python_gflops']:.2f}, "
                             f"{100 * e['python_gemm_fraction']:.1f} % | - |")
        l = s.get("latency", {})
        if "dvlinit_batch256_gemm_fraction" in l:
            lines.append(f"| 5 | inference, both networks, batch 256, 1 thread: GFLOP/s, fraction of GEMM peak | "
                         f"{l['dvlinit_batch256_gflops']:.2f}, {100 * l['dvlinit_batch256_gemm_fraction']:.1f} % | "
                         f"{l['python_batch256_gflops']:.2f}, {100 * l['python_batch256_gemm_fraction']:.1f} % | - |")
    for e in s.get("ddp", []):
        name = "ResAlignNet" if e["net"] == "resalign" else "DCNet"
        if "scaling_efficiency" not in e:
            continue
        no = "".join(f"; {what}: {fmt(e.get(f'ddp{name}_samples_per_s'))}, efficiency "
                     f"{e['scaling_efficiency' + name]:.2f}, waiting {100 * e['allreduce_share' + name]:.1f} %"
                     for name, what in (("_gloo", "through Gloo"), ("_no_overlap", "after backward"))
                     if "scaling_efficiency" + name in e)
        lines.append(f"| 6 | data-parallel {name}, batch {e['batch_per_rank']} per rank, 1 thread per rank, warm "
                     f"pass: 2 ranks' global samples/s; 1 rank's (waiting for the all-reduce "
                     f"{100 * e['allreduce_share']:.1f} % of the step{no}) | {fmt(e['ddp_samples_per_s'])}; "
                     f"{fmt(e['single_samples_per_s'])} | - | efficiency {e['scaling_efficiency']:.2f} |")
    if "logs" in s:
        g = s["logs"]
        lines.append(f"| 7 | reading a 1-hour ROS 1 bag ({g['bag_mb']:.0f} MB, {g['bag_messages']:,} messages): "
                     f"`log_bench read` process / rosbag's loop; `dvl_infer --method baseline` on it "
                     f"{g['bag_dvl_infer_wall_s']:.2f} s (process start {g['dvl_infer_startup_wall_s']:.2f} s) | "
                     f"{g['bag_dvlinit_wall_s']:.2f} s | {g['bag_python_read_s']:.2f} s | {g['bag_ratio_vs_python']:.2f} |")
        for comp in ("zstd", "none"):
            if f"mcap_{comp}_fraction_of_cat" in g:
                zc = (f"; `zstd -d` alone {g[f'mcap_{comp}_zstd_cli_mb_per_s']:.0f} MB/s, "
                      f"{100 * g[f'mcap_{comp}_zstd_cli_fraction_of_cat']:.1f} % of cat"
                      if f"mcap_{comp}_zstd_cli_fraction_of_cat" in g else "")
                lines.append(f"| 7 | reading a 1-hour MCAP, {comp} chunks ({g[f'mcap_{comp}_mb']:.1f} MB), MB/s of "
                             f"the file: reader / `cat`{zc} | {g[f'mcap_{comp}_reader_mb_per_s']:.0f} | "
                             f"cat {g[f'mcap_{comp}_cat_mb_per_s']:.0f} | "
                             f"{100 * g[f'mcap_{comp}_fraction_of_cat']:.1f} % of cat |")
    for m, g in s.get("python", {}).items():
        lines.append(f"| 8 | `dvlinit.initialize(method=\"{m}\")` on a 25 s window, 1 thread: Python / the same "
                     f"library call from C++ (median per call) | {g['cpp_median_us']:.0f} us | "
                     f"{g['python_median_us']:.0f} us | {g['python_over_cpp']:.3f} |")
    if "install" in s:
        g = s["install"]
        lines.append(f"| 9 | `dvl_infer --method full` on a 1-hour bag (calibration and applied log): "
                     f"`--install auto` / `--install none`, 1 thread (target <= 2) | {g['auto_wall_s']:.2f} s | "
                     f"{g['none_wall_s']:.2f} s | {g['auto_over_none']:.3f} |")
    keys = [k for k in ("latency_ratio_vs_python", "latency_ratio_vs_python_jit", "train_ratio_vs_python_b64",
                        "train_gemm_fraction_b256", "train_autodetect_peak_fraction_b256", "infer_peak_rss_mb",
                        "epoch_ratio_vs_python", "ddp_scaling_efficiency_2proc", "ddp_allreduce_share_2proc",
                        "bag_read_ratio_vs_python", "mcap_zstd_read_fraction_of_cat",
                        "python_initialize_ratio_full", "install_auto_ratio") if k in s and s[k] is not None]
    lines.append("")
    lines.append(", ".join(f"`{k}` = {s[k]:.3g}" for k in keys))
    return "\n".join(lines)


def machine_info(R):
    info = {"nproc": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()}
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal"):
                info["mem_total_mb"] = int(line.split()[1]) // 1024
    except OSError:
        pass
    q = subprocess.run([PY, "-c", "import torch, json; c = torch.__config__.show(); "
                        "print(json.dumps({'torch': torch.__version__, 'blas_info': "
                        "[p.split('=')[1] for p in c.replace(',', ' ').split() if p.startswith('BLAS_INFO=')], "
                        "'mkldnn': torch.backends.mkldnn.is_available(), 'threads': torch.get_num_threads()}))"],
                       stdout=subprocess.PIPE, text=True)
    if q.returncode == 0:
        info["python_torch"] = json.loads(q.stdout)
    for alt in ("libblas.so.3-x86_64-linux-gnu", "liblapack.so.3-x86_64-linux-gnu"):
        p = f"/etc/alternatives/{alt}"
        if os.path.exists(p):
            info.setdefault("blas_alternatives", {})[alt] = os.path.realpath(p)
    q = subprocess.run(["dpkg-query", "-W", "-f", "${Package} ${Version} ${Status}\\n", "libtorch-dev",
                        "python3-torch", "libopenblas0-openmp", "libopenblas0-pthread", "libblas3"],
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    info["packages"] = {l.split()[0]: l.split()[1] for l in q.stdout.splitlines() if "install ok installed" in l}
    info["env"] = {k: v for k, v in os.environ.items() if k.startswith(("OMP_", "OPENBLAS_", "MKL_", "GOMP_", "KMP_"))}
    try:
        info["cpu_flags_simd"] = sorted({f for line in open("/proc/cpuinfo") if line.startswith("flags")
                                         for f in line.split(":", 1)[1].split() if f.startswith(("avx", "fma"))})
    except OSError:
        pass
    tool = R.b("train_resalign")
    if os.path.exists(tool):
        q = subprocess.run(["ldd", tool], stdout=subprocess.PIPE, text=True)
        info["train_resalign_blas"] = sorted({l.split()[0] for l in q.stdout.splitlines()
                                              if "blas" in l or "lapack" in l or "omp" in l})
    return info


def git_info():
    def g(*args):
        q = subprocess.run(["git", "-C", ROOT, *args], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        return q.stdout.strip() if q.returncode == 0 else None
    st = g("status", "--porcelain")
    return {"commit": g("rev-parse", "HEAD"), "modified_files": None if st is None else len(st.splitlines())}


def write_atomic(path, text):
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    tmp = os.path.join(d, f".{os.path.basename(path)}.tmp.{os.getpid()}")
    try:
        with open(tmp, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


META_KEYS = ["schema", "mode", "command", "started", "run_seconds", "repeats", "figures_run", "machine", "git",
             "build_dir", "data", "packs"]


def assemble(meta, summary, flops, flop_check, raw):
    """results.json: metadata, the headline keys, definitions, figures, FLOPs, raw measurements."""
    return {**meta,
            **{k: v for k, v in summary.items() if not isinstance(v, (dict, list))},
            "definitions": DEFINITIONS,
            "figures": {k: v for k, v in summary.items() if isinstance(v, (dict, list))},
            "flops": None if flops is None else {
                "window": flops["window"], "convention": flops["convention"],
                **{n: {"forward_flops": flops[n]["forward_flops"], "train_flops": flops[n]["train_flops"],
                       "forward_flops_executed": flops[n].get("forward_flops_executed", flops[n]["forward_flops"]),
                       "train_flops_executed": flops[n].get("train_flops_executed", flops[n]["train_flops"]),
                       "parameters": flops[n]["parameters"], "layers": flops[n]["layers"]}
                   for n in ("resalignnet", "dcnet")},
                "python_crosscheck": flop_check},
            "raw": raw}


def resummarise(old):
    meta = {k: old[k] for k in META_KEYS if k in old}
    meta["resummarised"] = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    flops = old.get("flops")
    check = flops.get("python_crosscheck") if flops else None
    return assemble(meta, summarise(old["raw"], flops), flops, check, old["raw"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short run: small packs, fewer samples and calls, 1 repeat")
    ap.add_argument("--only", default=",".join(FIGURES), help="figures to run (comma-separated): " + ",".join(FIGURES))
    ap.add_argument("--repeats", type=int, help="interleaved repeats (default 3, --quick 1)")
    ap.add_argument("--build-dir", default=os.environ.get("BUILD_DIR", os.path.join(ROOT, "build")))
    ap.add_argument("--data", default=os.environ.get("DVLINIT_AKIT_DIR", os.path.join(ROOT, "..", "shared", "data", "akit")))
    ap.add_argument("--work", default=os.path.join(ROOT, "runs", "bench"), help="work folder (packs are cached here)")
    ap.add_argument("--out", help="results file (default bench/results.json; with --only a subset of the figures, "
                    "WORK/results_partial.json)")
    ap.add_argument("--table", metavar="RESULTS", help="only print the table of a results.json")
    ap.add_argument("--resummarise", metavar="RESULTS",
                    help="recompute the summary of a results.json from its raw measurements (no new measurement; "
                         "rewrites the file, or --out)")
    a = ap.parse_args()
    if a.table:
        print(table(json.load(open(a.table))))
        return
    if a.resummarise:
        res = resummarise(json.load(open(a.resummarise)))
        write_atomic(a.out or a.resummarise, json.dumps(res, indent=1) + "\n")
        print(table(res))
        return
    only = [f.strip() for f in a.only.split(",") if f.strip()]
    bad = [f for f in only if f not in FIGURES]
    if bad:
        ap.error(f"--only: unknown figure(s) {bad}; expected some of {FIGURES}")
    a.build_dir = os.path.abspath(a.build_dir)
    a.work = os.path.abspath(a.work)
    if not a.out:
        a.out = (os.path.join(HERE, "results.json") if set(only) == set(FIGURES)
                 else os.path.join(a.work, "results_partial.json"))
    a.repeats = a.repeats or (1 if a.quick else 3)
    a.calls = 200 if a.quick else 1000
    a.gemm_blocks = 5 if a.quick else 10
    a.epoch_threads = min(2, os.cpu_count() or 1)
    a.train_samples = {"resalign": 512 if a.quick else 3840, "dcnet": 1024 if a.quick else 15360}
    a.epoch_fraction_factor = 0.25 if a.quick else 1.0  # quick: a quarter of the configs' epoch
    tools = {"train": ["train_resalign", "train_dcnet", "dvl_pack", "bench_flops", "bench_gemm"],
             "epoch": ["train_resalign", "train_dcnet", "dvl_pack"], "latency": ["bench_latency", "bench_flops"],
             "infer": ["dvl_infer"], "gemm": ["bench_gemm", "bench_flops"],
             "ddp": ["train_resalign", "train_dcnet", "dvl_pack"],
             "logs": ["log_bench", "dvl_infer", "dvl_simulate"], "python": ["bench_initialize"],
             "install": ["log_bench", "dvl_infer", "dvl_simulate"]}
    missing = sorted({t for f in only for t in tools[f] if not os.path.exists(os.path.join(a.build_dir, "bin", t))})
    if missing:
        sys.exit(f"bench: {', '.join(missing)} not in {a.build_dir}/bin; build first: scripts/setup.sh, or "
                 f"cmake --build {a.build_dir} --target {' '.join(missing)}")
    os.makedirs(a.work, exist_ok=True)
    raw_file = os.path.join(a.work, "raw.jsonl")
    if os.path.exists(raw_file):
        os.remove(raw_file)
    R = Runner(a)
    t_start = time.perf_counter()
    started = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    load_before = os.getloadavg()
    info = machine_info(R)
    log(f"{'quick' if a.quick else 'full'} run, figures {only}, {a.repeats} repeat(s), build {a.build_dir}, "
        f"work {a.work}; load average {load_before[0]:.2f}")
    if load_before[0] > 0.5 * (os.cpu_count() or 1):
        log(f"WARNING: the machine is busy (load average {load_before[0]:.2f} on {os.cpu_count()} cores): "
            "timings, above all the 2-thread ones, will be noisy; results.json records the load of every run")

    data, data_kind = prepare_data(R) if any(f in only for f in ("train", "epoch", "infer", "ddp")) else (None, None)
    packs = {}
    if "train" in only or "epoch" in only or "ddp" in only:
        # Throughput packs: a few draws (the rate does not depend on the pack size, the
        # validation pass of each dvlinit run does). Epoch packs: the configs' own.
        # ResAlignNet's config draws many ETCs at a long stride: a fifth of them (a hundredth for
        # --quick) gives a throughput pack of about 15,000 windows.
        ra_draws = int(config_value(NETS["resalign"][2], "draws_per_trajectory"))
        draws = {"resalign": (max(2, ra_draws // 100), max(8, ra_draws // 5), ra_draws),
                 "dcnet": (4, int(config_value(NETS["dcnet"][2], "draws_per_trajectory")),
                           int(config_value(NETS["dcnet"][2], "draws_per_trajectory")))}
        for net, (q, thr, full) in draws.items():
            if "train" in only or "ddp" in only:
                packs[("thr", net)] = pack(R, data, net, q if a.quick else thr, "thr")
            if "epoch" in only:
                packs[("epoch", net)] = pack(R, data, net, q if a.quick else full, "quick" if a.quick else "full")
    flops, flop_check = None, None
    if any(f in only for f in ("train", "latency", "gemm")):
        flops, flop_check = flop_counts(R)
        log(f"FLOPs per window (forward): ResAlignNet {flops['resalignnet']['forward_flops']:,}, "
            f"DCNet {flops['dcnet']['forward_flops']:,}; Python cross-check "
            f"{'matches' if all(c['per_layer_match'] for c in flop_check.values()) else 'DIFFERS'}")
    cases = [(net, b, t) for net in ("resalign", "dcnet") for b in (64, 256) for t in (1, 2)]
    logs = prepare_logs(R) if "logs" in only or "install" in only else None
    for rep in range(a.repeats):
        log(f"repeat {rep + 1}/{a.repeats}")
        if "gemm" in only:
            fig_gemm(R, rep)
        if "latency" in only:
            fig_latency(R, rep)
        if "infer" in only:
            fig_infer(R, data, rep)
        if "train" in only:
            fig_train(R, packs, rep, cases)
        if "epoch" in only:
            fig_epoch(R, packs, rep)
        if "ddp" in only:
            fig_ddp(R, packs, rep, [("resalign", 64), ("resalign", 256), ("dcnet", 64)])
        if "logs" in only:
            fig_logs(R, logs, rep)
        if "python" in only:
            fig_python(R, rep)
        if "install" in only:
            fig_install(R, logs, rep)
    # The peak once more at the end of the run: the machine may have changed under us.
    if "gemm" in only and a.repeats > 1:
        fig_gemm(R, a.repeats)
    summary = summarise(R.raw, flops)
    loads = [r["load1_before"] for r in R.raw if "load1_before" in r]
    cpp_torch = [r["torch"] for r in R.raw if r["figure"] == "gemm" and r["impl"] == "dvlinit" and "torch" in r]
    if cpp_torch:
        info["cpp_torch"] = cpp_torch[0]
    meta = {"schema": "dvlinit-bench-v1",
            "mode": "quick" if a.quick else "full",
            "command": " ".join(["scripts/bench.sh"] + sys.argv[1:]),
            "started": started,
            "run_seconds": round(time.perf_counter() - t_start, 1),
            "repeats": a.repeats, "figures_run": only,
            "machine": {**info, "load_average_before": load_before, "load_average_after": os.getloadavg(),
                        "load1_during_runs": {"median": median(loads), "max": max(loads) if loads else None}},
            "git": git_info(), "build_dir": a.build_dir, "data": {"folder": data, "kind": data_kind},
            "packs": {f"{k[0]}_{k[1]}": {"file": v[0], "windows": v[1], "train_windows": v[2]}
                      for k, v in packs.items()}}
    res = assemble(meta, summary, flops, flop_check, R.raw)
    write_atomic(a.out, json.dumps(res, indent=1) + "\n")
    log(f"wrote {a.out} ({res['run_seconds']:.0f} s)")
    print(table(res))


if __name__ == "__main__":
    main()
