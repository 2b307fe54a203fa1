#version 450
// LiDAR ring: inverse depth 1 / (-z) in 1/m, one float per pixel (0 = no surface). The LiDAR
// interpolates it bilinearly (exact on planes: 1/z is affine in image coordinates).
#include "../common/position_gbuffer.frag.glsl"

layout(location = 0) out vec4 outInverseDepthMap;
void main() {
  float z = inPosition.z / inPosition.w;
  outInverseDepthMap = vec4(z < 0.0 ? -1.0 / z : 0.0, 0.0, 0.0, 1.0);
}
