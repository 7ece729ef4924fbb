#pragma once
/// Stand-in TorchScript models for tests: files in the format of PROTOCOL section 6 (a `forward`
/// and a `predict` method, metadata.json with kind, protocol, window, rate and normalisation) that
/// load_torchscript and the tools accept like trained ones, but whose outputs are given numbers:
/// a ResAlignNet that says the same [phi, theta, psi] (with their 1-sigma) of every window, a
/// DCNet that says the same k and b (with their 1-sigma), or a DCNet probe that reports what it
/// was given (the window mean of reference minus aligned DVL as its b). The outputs are float64
/// buffers, so they reach the pipeline bit for bit (run_model casts to float64, a no-op here).
/// Torch-free: the files are written by standin_models.cpp, compiled once.
#include <filesystem>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit::test {

/// A ResAlignNet file: forward gives euler_deg ([phi, theta, psi] of T_d^b [deg]) for every
/// window, predict those and sigma_deg.
void write_standin_resalignnet(const std::filesystem::path& file, const Vec3& euler_deg,
                               const Vec3& sigma_deg, int window = 25, double rate_hz = 1.0);

/// A DCNet file: forward gives [k (3), b (3)] for every window, predict those and their sigmas.
void write_standin_dcnet(const std::filesystem::path& file, const Vec3& k, const Vec3& b,
                         const Vec3& k_sigma, const Vec3& b_sigma, int window = 25,
                         double rate_hz = 1.0);

/// A DCNet probe: k = 0 and b = the window mean of (reference - aligned DVL), channels [0:3] minus
/// [3:6] of its input, in float64 (so the only error is the float32 rounding of the input); its
/// sigmas are `sigma` for all six. It shows which DVL (which frame) and which channel order the
/// pipeline hands DCNet.
void write_probe_dcnet(const std::filesystem::path& file, double sigma, int window = 25,
                       double rate_hz = 1.0);

}  // namespace dvlinit::test
