#version 450
// drivesim depth pack, composite pass: the gbuffer position as one float of metric depth per
// pixel ("DepthMap", r32sfloat), so the env reads depth without touching the position image.
#include "../common/metric_depth.glsl"

layout(set = 0, binding = 0) uniform sampler2D samplerPosition;
layout(location = 0) in vec2 inUV;
layout(location = 0) out vec4 outDepthMap;

void main() {
  outDepthMap = vec4(metricDepth(texelFetch(samplerPosition, ivec2(gl_FragCoord.xy), 0)), 0.0, 0.0, 1.0);
}
