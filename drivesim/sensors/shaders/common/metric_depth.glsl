// Metric depth of a gbuffer position (OpenGL camera frame: depth = -z). Pixels no surface
// was drawn to keep the cleared position (w = 0) and read NO_SURFACE_DEPTH; the env clamps
// the image to the camera's far plane, which a composite pass has no uniform for.
const float NO_SURFACE_DEPTH = 3.0e38;

bool surfaceHit(vec4 position) {
  return position.w > 0.5 && position.z < 0.0;
}

float metricDepth(vec4 position) {
  return surfaceHit(position) ? -position.z : NO_SURFACE_DEPTH;
}
