#version 450
// camera-frame position in float metres (w = 1 on a hit), read by the DepthMap composite
#include "../common/position_gbuffer.frag.glsl"

layout(location = 0) out vec4 outPosition;
void main() {
  outPosition = vec4(inPosition.xyz / inPosition.w, 1.0);
}
