# ResAlignNet and DCNet (torch::nn) and their TorchScript export.
