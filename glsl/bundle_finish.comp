#version 450
// Ray bundles: the end of a bounce. E_k (accumulated over the D directions) joins the
// total and becomes the next bounce's source. `precise`: the same bits every run.

layout(local_size_x = 64) in;

layout(set = 0, binding = 4) buffer Prev { vec4 prev[]; };
layout(set = 0, binding = 7) buffer Total { vec4 total[]; };
layout(set = 0, binding = 10) buffer Acc { vec4 acc[]; };

layout(push_constant) uniform Push {
    uint ids;
} pc;

void main() {
    uint i = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x
        + gl_LocalInvocationID.x;
    if (i >= pc.ids) {
        return;
    }
    vec3 e = acc[i].rgb;
    prev[i] = vec4(e, 0.0);
    precise vec3 t = total[i].rgb + e;
    total[i] = vec4(t, 0.0);
    acc[i] = vec4(0.0);
}
