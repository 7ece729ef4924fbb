#include "dvlinit/app/bindings.hpp"

namespace dvlinit {

void bind_etc_ranges(ConfigBinder& binder, noise::EtcRanges& r) {
  binder.bind("etc_ranges.euler_deg", r.euler_deg, "training Euler angle range lo,hi [deg]");
  binder.bind("etc_ranges.scale_pct", r.scale_pct, "training scale factor range lo,hi [%]");
  binder.bind("etc_ranges.bias_beam", r.bias_beam, "training beam bias range lo,hi [m/s]");
  binder.bind("etc_ranges.dvl_std", r.dvl_std, "training beam noise STD range lo,hi [m/s]");
  binder.bind("etc_ranges.gnss_std", r.gnss_std, "training reference noise STD range lo,hi [m/s]");
  binder.bind("etc_ranges.exclusion_deg", r.exclusion_deg,
              "reject training draws this close on all 3 angles to an evaluation ETC [deg]");
}

}  // namespace dvlinit
