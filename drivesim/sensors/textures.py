"""Names of the pictures drivesim's shader packs write (``shaders/*``) and the sensors read.

One place for them: the GLSL output names, the ManiSkill texture configs and the sensors
that read the pictures must agree, and a typo would only show as a missing-key error at
the first frame.
"""

COLOR = "Color"
"""lit colour, r8g8b8a8 (``rgbd`` pack)"""
DEPTH_MAP = "DepthMap"
"""metres along the optical axis, r32sfloat (``rgbd`` and ``depth`` packs); SAPIEN treats names
ending in "Depth" as depth attachments, hence "Map" """
INVERSE_DEPTH_MAP = "InverseDepthMap"
"""1 / depth in 1/m, 0 where nothing was drawn, r32sfloat (``ring`` pack, the LiDAR ring)"""
SEGMENTATION = "Segmentation"
"""the drawn object's ids (render shape, actor per-scene id, 0, 0), r32g32b32a32uint, 0 where
nothing was drawn (``semantic`` pack)"""
POSITION = "Position"
"""camera-frame position, rgba32f (gbuffer of every pack; read by tests only)"""

#: every picture whose global SAPIEN format :mod:`drivesim.sensors.shader_packs` pins
PINNED_FORMATS = {
    COLOR: "r8g8b8a8unorm",
    "ColorRaw": "r8g8b8a8unorm",
    POSITION: "r32g32b32a32sfloat",
    DEPTH_MAP: "r32sfloat",
    INVERSE_DEPTH_MAP: "r32sfloat",
    SEGMENTATION: "r32g32b32a32uint",
}
#: SAPIEN's own formats for the pinned pictures, restored after drivesim's cameras are made
SAPIEN_FORMATS = {name: "r32g32b32a32uint" if name == SEGMENTATION else "r32g32b32a32sfloat"
                  for name in (*PINNED_FORMATS, "PositionSegmentation")}
