dvlinit_library(noise
  SOURCES src/etc.cpp src/noise_model.cpp
  PUBLIC_LIBS dvlinit::core
  PRIVATE_LIBS dvlinit::toml)
dvlinit_sanitize(dvlinit_noise)
