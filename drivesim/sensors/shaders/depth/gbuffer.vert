#version 450
// the position-only gbuffer pass shared by the depth, ring, ring_labels and semantic packs
#include "../common/position_gbuffer.vert.glsl"
