#version 450
// drivesim lidar pack, composite pass: per pixel what the LiDAR sampler reads, so that all
// per-pixel work runs inside the renderer and Python only gathers beams ("LidarCell", rgba32f):
//   x = inverse depth 1 / (-z) (0 = no surface), y = range |p| (0 = no surface),
//   z = 1 if the 2x2 cell whose top-left pixel this is lies on one plane, else 0, w = 1.
// The planarity test is drivesim.sensors.lidar.planar_cells (its docstring has the rule);
// tests/drivesim/test_lidar_shader.py checks the two agree on rendered frames.
#include "../common/metric_depth.glsl"

layout(set = 0, binding = 0) uniform sampler2D samplerPosition;
layout(location = 0) in vec2 inUV;
layout(location = 0) out vec4 outLidarCell;

const float PLANAR_RTOL = 2e-3;  // drivesim.sensors.lidar._PLANAR_RTOL

float inverseDepth(ivec2 pixel) {
  vec4 p = texelFetch(samplerPosition, pixel, 0);
  return surfaceHit(p) ? 1.0 / max(-p.z, 1e-6) : 0.0;
}

bool allHit(float a, float b, float c) {
  return a > 0.0 && b > 0.0 && c > 0.0;
}

// a fully-hit triplet whose relative second difference of inverse depth is not ~0
bool bent(float a, float b, float c) {
  return allHit(a, b, c) && abs((a + c) - 2.0 * b) > PLANAR_RTOL * b;
}

void main() {
  ivec2 size = textureSize(samplerPosition, 0);
  ivec2 px = ivec2(gl_FragCoord.xy);
  vec4 p = texelFetch(samplerPosition, px, 0);
  bool hit = surfaceHit(p);
  float planar = 0.0;
  if (px.x >= 1 && px.y >= 1 && px.x <= size.x - 3 && px.y <= size.y - 3) {
    float s[4][4];  // inverse depth of the 4x4 stencil: rows r0-1..r0+2, columns c0-1..c0+2
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        s[i][j] = inverseDepth(px + ivec2(j - 1, i - 1));
    bool bad = false;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 2; ++j)
        bad = bad || bent(s[i][j], s[i][j + 1], s[i][j + 2]) || bent(s[j][i], s[j + 1][i], s[j + 2][i]);
    // each row and column of the cell has a fully-hit triplet straddling the cell
    bool covered = true;
    for (int k = 1; k < 3; ++k) {
      covered = covered && (allHit(s[k][0], s[k][1], s[k][2]) || allHit(s[k][1], s[k][2], s[k][3]))
                        && (allHit(s[0][k], s[1][k], s[2][k]) || allHit(s[1][k], s[2][k], s[3][k]));
    }
    planar = (covered && !bad) ? 1.0 : 0.0;
  }
  outLidarCell = vec4(hit ? 1.0 / max(-p.z, 1e-6) : 0.0, hit ? length(p.xyz) : 0.0, planar, 1.0);
}
