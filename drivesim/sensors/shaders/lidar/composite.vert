#version 450
#include "../common/fullscreen.vert.glsl"
