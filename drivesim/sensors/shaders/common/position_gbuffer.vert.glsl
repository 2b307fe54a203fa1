// drivesim position-only gbuffer pass (LiDAR ring, depth camera): vertices to camera space, nothing else
// (no normals, UVs or lighting), so lavapipe only rasterises. SAPIEN reflects the descriptor
// sets of the gbuffer pass, so the object data buffer must be declared even though unused.
#include "../common/position_gbuffer_sets.glsl"
// SAPIEN requires every camera shader to declare the same vertex layout; only position is used.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec3 tangent;
layout(location = 4) in vec3 bitangent;
layout(location = 0) out vec4 outPosition;
void main() {
  outPosition = cameraBuffer.viewMatrix * (objectTransformBuffer.modelMatrix * vec4(position, 1));
  gl_Position = cameraBuffer.projectionMatrix * outPosition;
}
