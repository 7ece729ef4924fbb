// Aligns a synthetic window with the installed baseline and checks the result.
#include <dvlinit/pipeline/baseline.hpp>
#include <iostream>

int main() {
  using namespace dvlinit;
  const Mat3 T = euler_deg_to_matrix(Vec3(1.0, -2.0, 3.0));
  Series3 v_d(4, 3), v_b(4, 3);
  v_d << 2, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1;
  v_b = v_d * T.transpose();
  const double err = geodesic_angle_deg(pipeline::align_svd(v_b, v_d), T);
  std::cout << "consumer: alignment error " << err << " deg\n";
  return err < 1e-9 ? 0 : 1;
}
