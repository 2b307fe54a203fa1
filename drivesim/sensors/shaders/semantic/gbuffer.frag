#version 450
// semantic camera: the drawn object's segmentation ids (x = render shape, y = actor
// per-scene id), 0 where nothing was drawn; the sensor maps actor ids to classes
#include "../common/position_gbuffer.frag.glsl"

layout(location = 0) out uvec4 outSegmentation;
void main() {
  outSegmentation = objectDataBuffer.segmentation;
}
