#pragma once
/// Pre-alignment by the window's mean velocity direction, a parameter-free layer
/// of ResAlignNet (option `prealign`).
///
/// On a nearly constant-velocity window two of the three alignment angles are
/// fixed by the direction of the mean velocity, seen in both frames; only the
/// rotation about that direction needs the network. The layer takes the rotation
/// Q0 that carries the mean DVL direction onto the mean reference direction with
/// no twist about either (the minimal rotation), feeds the network
/// `[v_b_ref, Q0 v_d_meas]`, and reads the network's three angles as the rest:
/// `T_d^b = R(phi, theta, psi) Q0`, returned as its own `[phi, theta, psi]`.
/// Without prealign the network's angles are T_d^b's directly.
///
/// The math has one home, TorchScript source (kPrealignSource): the exported
/// model carries it as methods, and training runs the same source compiled into
/// a helper module (autograd flows through it).
#include <torch/script.h>

namespace dvlinit::models {

/// Methods `_prealign(self, x: [B, 6, W]) -> ([v_b_ref, Q0 v_d_meas] [B, 6, W], Q0 [B, 3, 3])` and
/// `_compose(self, e_deg: [B, 3], q: [B, 3, 3]) -> [B, 3]` (Euler angles of
/// R(e) q in degrees, PROTOCOL section 1: R = Rz(psi) Ry(theta) Rx(phi)).
/// Zero or anti-parallel mean velocities give finite Q0 (the identity for zeros).
extern const char* const kPrealignSource;

/// A module holding only the kPrealignSource methods, for training-time use.
torch::jit::Module prealign_module();

/// `[B, 6, W]` -> `[B, 6, W]`: `[v_b_ref, Q0 v_d_meas]` and Q0 `[B, 3, 3]`.
std::pair<torch::Tensor, torch::Tensor> prealign_inputs(torch::jit::Module& m,
                                                        const torch::Tensor& x);

/// Euler angles [deg] of R(e_deg) q.
torch::Tensor compose_prealigned(torch::jit::Module& m, const torch::Tensor& e_deg,
                                 const torch::Tensor& q);

}  // namespace dvlinit::models
