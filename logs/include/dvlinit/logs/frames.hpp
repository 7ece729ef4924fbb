#pragma once
/// Axes conventions of the inputs (PROTOCOL section 1): internally everything is FRD (body x
/// forward, y starboard, z down; NED world); a forward-left-up input (REP-103 base_link, ENU
/// world) is turned by P = diag(1, -1, -1) on reading. A stream carries the convention it was
/// read in, so that outputs can be given back in it.
#include <string>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit::logs {

/// Body-frame convention of an input: forward-right-down (A-KIT, NED world) or forward-left-up
/// (REP-103 base_link, ENU world).
enum class BodyFrame { frd, flu };
const char* body_frame_name(BodyFrame f);
/// "frd" or "flu" (case-insensitive); throws ConfigError naming `what`.
BodyFrame parse_body_frame(const std::string& name, const std::string& what);
/// P = diag(1, -1, -1): FLU <-> FRD for vectors; rotations turn as P R P.
Mat3 flu_frd();
/// The turn of a vector given in convention f into FRD: P for FLU, the identity for FRD.
Mat3 to_frd(BodyFrame f);
/// A DVL axes convention (--dvl-frame): "frd", "flu", or three Euler angles [deg] "phi,theta,psi"
/// (ZYX) of R with v_frd = R v_as_logged. Throws ConfigError naming `what` and the accepted forms.
Mat3 parse_dvl_axes(const std::string& text, const std::string& what);

}  // namespace dvlinit::logs
