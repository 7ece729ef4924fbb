# The tools' frame, their only link to CLI11: run_tool (parse, run, exit codes), ConfigBinder
# (a TOML config file plus flag overrides) and the keys of the library options the tools share.
# Linked by tools and tests, and by the training tools' run (dvlinit::train_tool, train/); no other
# library links it.
dvlinit_library(app
  SOURCES src/tool.cpp src/cli_config.cpp src/bindings.cpp src/trajectories.cpp
  PUBLIC_LIBS dvlinit::noise dvlinit::logs dvlinit::toml CLI11::CLI11)
dvlinit_sanitize(dvlinit_app)
