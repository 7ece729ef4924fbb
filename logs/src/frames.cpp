#include "dvlinit/logs/frames.hpp"

#include <cctype>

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

}  // namespace dvlinit::logs
