#version 450
// the position-only gbuffer pass shared by the depth and position packs
#include "../common/position_gbuffer.frag.glsl"
