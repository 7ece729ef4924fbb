#pragma once
/// The way back from an exported TorchScript file (export.hpp) to a trainable module, for
/// fine-tuning a shipped model on a user's own vehicle (train_resalign / train_dcnet --init-from).
///
/// The architecture comes from the file's metadata; the weights from its parameters:
/// - ResAlignNet: every convolution was stored with its BatchNorm folded in (w' = w gamma / s,
///   b' = beta + (b - mean) gamma / s). The import sets the convolution to w' and the BatchNorm to
///   gamma = 1, beta = b', running mean 0 and running variance 1 - eps, which in eval mode is
///   exactly the exported function; fine-tuning then keeps the BatchNorm statistics frozen
///   (freeze_batchnorm), since batch statistics would replace them with another normalisation.
///   Convolutions stored as ShortConvPlan matrices give back the taps the window uses; the others
///   never meet a sample at this window and are set to 0.
/// - DCNet: the dilated first layer was stored as an undilated matrix and head 2's first layer
///   reshaped; both are reshaped back.
/// The normalisation buffers come from the file too, so the fine-tuned network sees its inputs
/// as the original did.
#include "dvlinit/models/dcnet.hpp"
#include "dvlinit/models/resalignnet.hpp"
#include "dvlinit/models/torchscript_io.hpp"

namespace dvlinit::models {

/// A trainable ResAlignNet equal (in eval mode) to the exported model. Throws std::runtime_error
/// naming the file when the metadata or a parameter does not match the architecture.
ResAlignNet import_resalignnet(const LoadedModel& model, const std::string& file);
/// A trainable DCNet equal (in eval mode, dropout off) to the exported model.
DCNet import_dcnet(const LoadedModel& model, const std::string& file);

/// Puts every BatchNorm of a module in eval mode (statistics frozen, affine parameters still
/// trained); call after module.train().
void freeze_batchnorm(torch::nn::Module& module);

}  // namespace dvlinit::models
