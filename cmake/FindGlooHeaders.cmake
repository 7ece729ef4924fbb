# Gloo's headers (Debian: libgloo-dev). LibTorch's c10d/ProcessGroupGloo.hpp includes them and
# declares ProcessGroupGloo only with USE_C10D_GLOO defined; the library itself comes with
# LibTorch (libtorch_cpu links libgloo), so nothing more is linked.
#   find_package(GlooHeaders REQUIRED)  ->  GlooHeaders_INCLUDE_DIR
find_path(GlooHeaders_INCLUDE_DIR NAMES gloo/rendezvous/store.h gloo/config.h
  DOC "folder holding gloo/ (Gloo's headers, Debian package libgloo-dev)")
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(GlooHeaders
  REQUIRED_VARS GlooHeaders_INCLUDE_DIR
  REASON_FAILURE_MESSAGE "Gloo's headers are needed for data-parallel training: apt-get install libgloo-dev (scripts/setup.sh)")
mark_as_advanced(GlooHeaders_INCLUDE_DIR)
