#version 450
// the position-only gbuffer pass shared by the depth and ring packs
#include "../common/position_gbuffer.vert.glsl"
