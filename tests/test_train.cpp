// The training loop: split by trajectory, schedule, metrics, checkpoints,
// resume to the same result as an uninterrupted run, and a NaN loss that stops.
#include <torch/torch.h>
#undef CHECK  // glog's CHECK (pulled in by torch) must not shadow Catch's
#include <catch2/catch.hpp>
#include <fstream>

#include "dvlinit/models/export.hpp"
#include "dvlinit/models/torchscript_io.hpp"
#include "dvlinit/train/fused_adam.hpp"
#include "dvlinit/train/trainer.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;

namespace {

/// Random windows whose target is a linear function of the input, 3 trajectories.
train::TensorSet synthetic_set(int64_t n, int64_t w) {
  torch::manual_seed(7);
  train::TensorSet s;
  s.inputs = torch::randn({n, 6, w});
  s.euler_deg = s.inputs.mean(2).slice(1, 0, 3) * 3.0;
  s.trajectory = (torch::arange(n) % 3 + 1).to(torch::kInt32);
  return s;
}

struct Run {
  models::ResAlignNet net{nullptr};
  train::Task task;
};

Run make_run(int64_t w, bool prealign = false) {
  torch::manual_seed(3);
  Run r;
  r.net = models::ResAlignNet(models::ResAlignNetOptions(w).base_channels(8).prealign(prealign));
  auto net = r.net;
  r.task.kind = "resalignnet";
  r.task.module = net.ptr();
  r.task.forward = [net](const torch::Tensor& x) mutable { return net->forward(x); };
  r.task.loss = [](const torch::Tensor& out, const train::TensorSet& b) {
    return torch::mse_loss(out, b.euler_deg);
  };
  r.task.export_model = [net](const nlohmann::json& m, const std::filesystem::path& f) {
    models::export_torchscript(net, m, f);
  };
  return r;
}

train::TrainConfig small_config(const std::filesystem::path& out) {
  train::TrainConfig c;
  c.data = "in-memory";
  c.out = out.string();
  c.epochs = 3;
  c.batch_size = 16;
  c.threads = 1;
  c.val_trajectories = {3};
  c.patience = 10;
  return c;
}

std::vector<torch::Tensor> params_of(torch::nn::Module& m) {
  std::vector<torch::Tensor> p;
  for (const auto& t : m.parameters()) p.push_back(t.detach().clone());
  for (const auto& t : m.buffers()) p.push_back(t.detach().clone());
  return p;
}

}  // namespace

TEST_CASE("split by trajectory never splits a trajectory", "[train]") {
  const auto all = synthetic_set(60, 25);
  const auto [tr, va] = train::split_by_trajectory(all, {2});
  CHECK(va.size() == 20);
  CHECK(tr.size() == 40);
  CHECK(va.trajectory.eq(2).all().item<bool>());
  CHECK(tr.trajectory.ne(2).all().item<bool>());
  CHECK_THROWS_WITH(train::split_by_trajectory(all, {9}), Contains("no window of trajectories 9"));
  CHECK_THROWS_WITH(train::split_by_trajectory(all, {1, 2, 3}),
                    Contains("nothing is left to train on"));
}

TEST_CASE("learning-rate schedules", "[train]") {
  train::TrainConfig c;
  c.data = "x.h5";
  c.out = "run";
  c.lr = 1e-3;
  c.lr_min = 1e-5;
  c.epochs = 10;
  CHECK(train::learning_rate(c, 0) == Approx(1e-3));
  CHECK(train::learning_rate(c, 5) == Approx(1e-5 + 0.5 * (1e-3 - 1e-5)));
  CHECK(train::learning_rate(c, 9) < train::learning_rate(c, 8));
  c.schedule = "step";
  c.step_epochs = 3;
  c.step_gamma = 0.5;
  CHECK(train::learning_rate(c, 2) == Approx(1e-3));
  CHECK(train::learning_rate(c, 3) == Approx(5e-4));
  c.schedule = "bogus";
  const Validity bad = c.check();
  REQUIRE(bad);
  CHECK(bad->key == "schedule");
  CHECK_THAT(bad->expected, Contains("'bogus'"));
}

TEST_CASE("FusedAdam follows torch::optim::Adam and shares its checkpoints", "[train][adam]") {
  torch::manual_seed(5);
  torch::set_num_threads(2);
  // Two copies of the same parameters, one per optimizer; the same gradients each step.
  std::vector<torch::Tensor> a = {torch::randn({300, 7}), torch::randn({70001})};
  std::vector<torch::Tensor> b, start;
  for (auto& t : a) b.push_back(t.clone());
  for (auto& t : a) start.push_back(t.clone());
  for (auto& t : a) t.requires_grad_(true);
  for (auto& t : b) t.requires_grad_(true);
  const auto opts = torch::optim::AdamOptions(1e-2).weight_decay(1e-3);
  torch::optim::Adam reference(a, opts);
  train::FusedAdam fused(b, opts);
  for (int step = 0; step < 20; ++step) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      const auto g = torch::randn_like(a[i]) * (step % 3 == 0 ? 1e-4 : 1.0);
      a[i].mutable_grad() = g.clone();
      b[i].mutable_grad() = g.clone();
    }
    reference.step();
    fused.step();
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    INFO("parameter " << i << ": max abs difference " << (a[i] - b[i]).abs().max().item<double>());
    // Float rounding in another order, over 20 steps of up to lr = 1e-2 each.
    CHECK(torch::allclose(a[i], b[i], 1e-5, 1e-5));
    // They moved: the check compares two trajectories, not two copies of the start.
    CHECK((a[i].detach() - start[i]).abs().max().item<double>() > 0.05);
  }
  // The state is torch::optim::Adam's: a FusedAdam checkpoint loads into Adam and back.
  test::TempDir dir;
  const auto file = (dir.path / "opt.pt").string();
  torch::save(fused, file);
  torch::optim::Adam restored(a, opts);
  torch::load(restored, file);
  const auto& st = static_cast<const torch::optim::AdamParamState&>(
      *restored.state().at(c10::guts::to_string(a[1].unsafeGetTensorImpl())));
  CHECK(st.step() == 20);
  const auto& fs = static_cast<const torch::optim::AdamParamState&>(
      *fused.state().at(c10::guts::to_string(b[1].unsafeGetTensorImpl())));
  CHECK(torch::equal(st.exp_avg_sq(), fs.exp_avg_sq()));
  CHECK_THROWS(train::FusedAdam(b, torch::optim::AdamOptions(1e-3).amsgrad(true)));
  train::drop_gradients(fused);
  for (const auto& t : b) CHECK_FALSE(t.grad().defined());
}

TEST_CASE("a run writes metrics, checkpoint and model; a resumed run ends bit-identical",
          "[train]") {
  test::TempDir dir;
  const auto all = synthetic_set(96, 25);
  const auto [tr, va] = train::split_by_trajectory(all, {3});

  // Uninterrupted: 3 epochs.
  Run a = make_run(25, true);  // prealign, as configs/train_resalign.toml
  const auto ra = train::train(a.task, tr, va, small_config(dir.path / "a"), {{"rate_hz", 1.0}});
  CHECK(ra.epochs_run == 3);
  CHECK(std::filesystem::exists(dir.path / "a" / "checkpoint.pt"));
  CHECK(std::filesystem::exists(dir.path / "a" / "best.pt"));
  REQUIRE(std::filesystem::exists(ra.model_file));
  std::ifstream metrics(dir.path / "a" / "metrics.csv");
  std::string line;
  int rows = 0;
  while (std::getline(metrics, line)) ++rows;
  CHECK(rows == 4);  // header + 3 epochs
  const auto loaded = models::load_torchscript(ra.model_file, models::kKindResAlignNet, 25);
  CHECK(loaded.metadata["training"]["best_epoch"].get<int>() == ra.best_epoch);

  // Interrupted after 1 epoch, then resumed to 3.
  Run b = make_run(25, true);
  auto cfg1 = small_config(dir.path / "b");
  cfg1.epochs = 3;
  {
    // Stop after the first epoch by running a 1-epoch-long slice: epochs must
    // match for a resume, so interrupt via the stop flag after epoch 1 instead.
    auto loss = b.task.loss;
    int steps = 0;
    const int steps_per_epoch = static_cast<int>((tr.size() + 15) / 16);
    b.task.loss = [&, loss](const torch::Tensor& out, const train::TensorSet& batch) {
      if (++steps > steps_per_epoch) train::stop_requested().store(true);
      return loss(out, batch);
    };
    const auto rb = train::train(b.task, tr, va, cfg1, {{"rate_hz", 1.0}});
    train::stop_requested().store(false);
    CHECK(rb.interrupted);
    CHECK(rb.epochs_run == 1);
  }
  Run c = make_run(25, true);  // a new process would start from fresh weights
  auto cfg2 = small_config(dir.path / "b");
  cfg2.resume = (dir.path / "b").string();
  const auto rc = train::train(c.task, tr, va, cfg2, {{"rate_hz", 1.0}});
  CHECK(rc.epochs_run == 3);
  CHECK(rc.best_epoch == ra.best_epoch);
  CHECK(rc.best_val_loss == ra.best_val_loss);  // bit for bit with 1 thread
  const auto pa = params_of(*a.net), pc = params_of(*c.net);
  REQUIRE(pa.size() == pc.size());
  bool all_equal = true;
  for (std::size_t i = 0; i < pa.size(); ++i) all_equal = all_equal && torch::equal(pa[i], pc[i]);
  CHECK(all_equal);

  // A resume with other settings is refused, naming what differs.
  Run d = make_run(25, true);
  auto cfg3 = cfg2;
  cfg3.lr = 0.5;
  CHECK_THROWS_WITH(train::train(d.task, tr, va, cfg3, {}), Contains("lr"));
  // So is a resume into another architecture whose weights would load all the same.
  Run e = make_run(25, /*prealign=*/false);
  CHECK_THROWS_WITH(train::train(e.task, tr, va, cfg2, {}),
                    Contains("model") && Contains("prealign=false"));
  // And one with another intra-op thread count (its sums run in another order), naming the fix.
  Run f = make_run(25, true);
  auto cfg4 = cfg2;
  cfg4.threads = cfg2.threads + 1;
  CHECK_THROWS_WITH(train::train(f.task, tr, va, cfg4, {}),
                    Contains("threads (checkpoint " + std::to_string(cfg2.threads)) &&
                        Contains("--threads " + std::to_string(cfg2.threads)));
}

TEST_CASE(
    "determinism: the same seed gives the same weights after 2 epochs, bit for bit (1 thread)",
    "[train]") {
  test::TempDir dir;
  const auto all = synthetic_set(96, 25);
  const auto [tr, va] = train::split_by_trajectory(all, {3});
  auto run = [&](const std::string& name, int seed) {
    Run r = make_run(25);
    auto cfg = small_config(dir.path / name);
    cfg.epochs = 2;
    cfg.seed = seed;
    train::train(r.task, tr, va, cfg, {{"rate_hz", 1.0}});
    return params_of(*r.net);
  };
  const auto a = run("a", 5), b = run("b", 5), c = run("c", 6);
  REQUIRE(a.size() == b.size());
  bool same = true, differs = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    same = same && torch::equal(a[i], b[i]);
    differs = differs || !torch::equal(a[i], c[i]);
  }
  CHECK(same);
  CHECK(differs);  // another seed shuffles differently
}

TEST_CASE("a NaN loss stops the run with a clear error", "[train]") {
  test::TempDir dir;
  const auto all = synthetic_set(48, 25);
  const auto [tr, va] = train::split_by_trajectory(all, {3});
  Run r = make_run(25);
  r.task.loss = [](const torch::Tensor& out, const train::TensorSet&) {
    return out.sum() * std::nan("");
  };
  CHECK_THROWS_WITH(train::train(r.task, tr, va, small_config(dir.path), {}),
                    Contains("the loss is nan"));
}

TEST_CASE("training tools: help, bad config, missing pack", "[train][cli]") {
  test::TempDir dir;
  std::string out;
  CHECK(test::run(test::tool("train_resalign") + " --help", &out) == 0);
  CHECK_THAT(out, Contains("--batch-size"));
  CHECK_THAT(out, Contains("--resume"));
  const auto cfg = dir.path / "bad.toml";
  std::ofstream(cfg) << "epochs = 3\nbatch_sise = 4\n";
  CHECK(test::run(test::tool("train_dcnet") + " --config " + cfg.string() + " --data x.h5 --out " +
                      (dir.path / "run").string(),
                  &out) != 0);
  CHECK_THAT(out, Contains("batch_sise"));
  CHECK_THAT(out, Contains("bad.toml"));
  CHECK(test::run(test::tool("train_resalign") + " --data " + (dir.path / "none.h5").string() +
                      " --out " + (dir.path / "run").string(),
                  &out) != 0);
  CHECK_THAT(out, Contains("none.h5"));
  CHECK_FALSE(std::filesystem::exists(dir.path / "run" / "resalignnet.pt"));
}

TEST_CASE(
    "fine-tuning: --init-from starts from the exported model's function; sigmas are calibrated and "
    "exported",
    "[train][uncertainty]") {
  // A small pack of simulated straight runs, two short trainings with a 1-sigma head, then a
  // fine-tuning run from each export with a learning rate too small to move the weights: its
  // export must give the original's outputs (the import keeps the function, BatchNorm frozen).
  test::TempDir dir;
  const auto d = dir.path.string();
  REQUIRE(test::run(test::tool("dvl_simulate") + " --fleet 4 --seed 9 --duration-s 120 --out " + d +
                    "/fleet") == 0);
  std::string out;
  for (const std::string kind : {"resalign", "dcnet"}) {
    const std::string net = kind == "resalign" ? "resalignnet" : "dcnet";
    const std::string train = test::tool(kind == "resalign" ? "train_resalign" : "train_dcnet");
    const std::string arch = kind == "resalign" ? " --arch-base-channels 8 --arch-prealign" : "";
    INFO(kind);
    REQUIRE(test::run(test::tool("dvl_pack") + " --kind " + kind + " --data " + d +
                          "/fleet --trajectories 1,3,4 " +
                          "--draws-per-trajectory 3 --stride-s 10 --exclude-etcs '' --out " + d +
                          "/" + kind + ".h5",
                      &out) == 0);
    REQUIRE(test::run(train + " --data " + d + "/" + kind + ".h5 --out " + d + "/" + kind +
                          " --epochs 2 " + "--val-trajectories 4 --threads 1 --arch-uncertainty" +
                          arch,
                      &out) == 0);
    const auto first = models::load_torchscript(d + "/" + kind + "/" + net + ".pt", net);
    CHECK(first.module.find_method("predict").has_value());
    CHECK(first.metadata.at("calibration").at("sigma_scale").size() ==
          (kind == "resalign" ? 3u : 6u));
    CHECK(first.metadata.at("calibration").at("val_windows").get<int>() > 0);
    REQUIRE(test::run(train + " --data " + d + "/" + kind + ".h5 --out " + d + "/" + kind +
                          "_ft --epochs 1 " +
                          "--val-trajectories 4 --threads 1 --lr 1e-12 --lr-min 0 --init-from " +
                          d + "/" + kind + "/" + net + ".pt",
                      &out) == 0);
    CHECK_THAT(out, Contains("fine-tuning"));
    const auto tuned = models::load_torchscript(d + "/" + kind + "_ft/" + net + ".pt", net);
    CHECK(tuned.metadata.at("fine_tuned_from") == d + "/" + kind + "/" + net + ".pt");
    torch::manual_seed(1);
    const auto x = torch::randn({3, 6, 25}) * 0.3 +
                   torch::tensor({1.5, 0.0, 0.0, 1.5, 0.0, 0.0}).view({1, 6, 1});
    torch::NoGradGuard no_grad;
    auto a = first.module, b = tuned.module;
    const auto ya = a.get_method("predict")({x}).toTensor(),
               yb = b.get_method("predict")({x}).toTensor();
    INFO("max difference " << (ya - yb).abs().max().item<double>());
    // The means are kept to float rounding; the sigma scale is refitted on the validation windows.
    const int64_t n = kind == "resalign" ? 3 : 6;
    CHECK(torch::allclose(ya.slice(1, 0, n), yb.slice(1, 0, n), 1e-4, 1e-5));
  }
  // A model of another kind, or of another window, is refused before training.
  CHECK(test::run(test::tool("train_dcnet") + " --data " + d + "/dcnet.h5 --out " + d +
                      "/bad --epochs 1 " + "--val-trajectories 4 --init-from " + d +
                      "/resalign/resalignnet.pt",
                  &out) != 0);
  CHECK_THAT(out, Contains("resalignnet.pt"));
}
