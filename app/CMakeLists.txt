# The tools' frame, their only link to CLI11: run_tool (parse, run, exit codes), ConfigBinder
# (a TOML config file plus flag overrides) and the keys of the library options the tools share.
# Linked by tools and tests only; no library links it.
dvlinit_library(app
  SOURCES src/tool.cpp src/cli_config.cpp src/bindings.cpp
  PUBLIC_LIBS dvlinit::noise dvlinit::toml CLI11::CLI11)
dvlinit_sanitize(dvlinit_app)

if(DVLINIT_WITH_TORCH)
  # The training tools (train_resalign, train_dcnet): their options' keys and their run.
  dvlinit_library(app_train
    SOURCES src/training.cpp
    PUBLIC_LIBS dvlinit::app dvlinit::trainer)
endif()
