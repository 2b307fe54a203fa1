#version 450
// LiDAR ring with labels: the ring pack's inverse depth, and the drawn object's segmentation
// ids (y = actor per-scene id, 0 = no surface), from which the LiDAR takes each beam's class
#include "../common/position_gbuffer.frag.glsl"

layout(location = 0) out vec4 outInverseDepthMap;
layout(location = 1) out uvec4 outSegmentation;
void main() {
  float z = inPosition.z / inPosition.w;
  outInverseDepthMap = vec4(z < 0.0 ? -1.0 / z : 0.0, 0.0, 0.0, 1.0);
  outSegmentation = objectDataBuffer.segmentation;
}
