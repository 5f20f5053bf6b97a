#version 450
// Preview: meshes flat-shaded, albedo 0.5, under the ambient light and the first sun
// (unshadowed). The face normal comes from screen-space derivatives of the world
// position, which makes it face the camera whatever the triangle's winding.

#include "preview_push.glsl"

layout(location = 0) in vec3 world;
layout(location = 0) out vec4 color;

void main() {
    vec3 n = normalize(cross(dFdx(world), dFdy(world)));
    float lambert = max(dot(n, pc.sun_dir.xyz), 0.0);
    color = vec4(0.5 * (pc.ambient.rgb + pc.sun_color.rgb * lambert), 1.0);
}
