#include "dvlinit/logs/frames.hpp"

#include <cctype>
#include <sstream>

#include "dvlinit/core/errors.hpp"

namespace dvlinit::logs {

const char* body_frame_name(BodyFrame f) { return f == BodyFrame::flu ? "flu" : "frd"; }

BodyFrame parse_body_frame(const std::string& name, const std::string& what) {
  std::string n = name;
  for (auto& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "frd") return BodyFrame::frd;
  if (n == "flu") return BodyFrame::flu;
  throw ConfigError(what +
                    ": expected frd (forward-right-down) or flu (forward-left-up, REP-103), got '" +
                    name + "'");
}

Mat3 flu_frd() { return Vec3(1.0, -1.0, -1.0).asDiagonal(); }

Mat3 to_frd(BodyFrame f) { return f == BodyFrame::flu ? flu_frd() : Mat3::Identity(); }

Mat3 parse_dvl_axes(const std::string& text, const std::string& what) {
  std::string n = text;
  for (auto& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "frd") return Mat3::Identity();
  if (n == "flu") return flu_frd();
  Vec3 e;
  std::istringstream in(n);
  char sep1 = 0, sep2 = 0;
  if ((in >> e[0] >> sep1 >> e[1] >> sep2 >> e[2]) && sep1 == ',' && sep2 == ',' &&
      (in >> std::ws).eof() && e.allFinite())
    return euler_deg_to_matrix(e);
  throw ConfigError(what +
                    ": expected frd, flu or three Euler angles 'phi,theta,psi' [deg] of "
                    "the DVL's axes in FRD, got '" +
                    text + "'");
}

}  // namespace dvlinit::logs
