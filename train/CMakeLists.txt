# Packing (dvl_pack) and training tools (train_resalign, train_dcnet).
