#version 450
// Ray bundles (docs/bounces.md): one invocation a pixel of one direction's raster.
// It sorts the pixel's list by depth; every surface on the line receives along the
// way its front faces: a surface turning its back to the camera looks down the line
// (+v) at the next one, a surface facing the camera looks back (−v) at the previous
// one. Each such fragment counts toward its lumel's pixels for that sign, and where
// the surface it looks at faces it (a gap between the two), adds that surface's ρ·E
// of the previous bounce; nothing, a blocker or a back adds 0. The direction shader
// turns sum / count into light with the exact facing term (a ratio estimator, as the
// direct light's). Sums are 64-bit fixed point (2⁻²⁰ units) in two uints with an
// explicit carry: integer addition in any order gives the same bits, so the result
// does not depend on how fragments and invocations were scheduled.

layout(local_size_x = 64) in;

layout(set = 0, binding = 0) buffer Heads { uint heads[]; };
layout(set = 0, binding = 1) readonly buffer Nodes { uvec4 nodes[]; };
layout(set = 0, binding = 2) readonly buffer Next { uint next[]; };
// pairs: fragments that received from a facing neighbour, 64 bits (low, high).
layout(set = 0, binding = 3) buffer Counter { uint node_count; uint overflow; uint long_lists; uint pairs_lo; uint pairs_hi; };
layout(set = 0, binding = 4) readonly buffer Prev { vec4 prev[]; };
layout(set = 0, binding = 5) readonly buffer Albedo { vec4 albedo[]; };
// Per id: for +v then −v, three channels' (low, high) words, then the two counts.
layout(set = 0, binding = 6) buffer Sums { uint sums[]; };
// The first bounce's suns over a map F times finer than the lightmap (view.w = F; 0:
// none, E_{k-1} is prev's alone): the suns read at a terrain hit there, the rest of E_0
// from prev (src/gpu/bake/bundles.rs, SunMap).
layout(set = 0, binding = 11) readonly buffer Suns { vec4 suns[]; };

layout(push_constant) uniform Push {
    uvec4 grid;  // lightmap W, H, lumels W·H, framebuffer width
    uvec4 view;  // this direction's pixels along x and y, node capacity, sun map F
} pc;

const uint BLOCKER = 0x3FFFFFFFu;
const uint FRONT = 0x80000000u;
const uint MAX_LIST = 64u;
const float UNIT = 1048576.0;
const uint WORDS = 14u;

// Bilinear between the centres of a W×H map (prev's lumels, or the sun map when
// `fine`) at `at`, clamped to them. Written out and `precise` (no fused multiply-adds,
// no reassociation) so that the host's pairing under --reduce readback
// (src/gpu/bake/bundle_host.rs) computes the same bits.
vec3 bilinear(bool fine, uvec2 size, vec2 at) {
    vec2 s = clamp(at, vec2(0.0), vec2(size) - 1.0);
    ivec2 c = ivec2(floor(s));
    ivec2 d = min(c + 1, ivec2(size) - 1);
    vec2 f = s - vec2(c);
    uint w = size.x;
    uvec4 k = uvec4(uint(c.y) * w + uint(c.x), uint(c.y) * w + uint(d.x),
                    uint(d.y) * w + uint(c.x), uint(d.y) * w + uint(d.x));
    vec3 a = fine ? suns[k.x].rgb : prev[k.x].rgb;
    vec3 b = fine ? suns[k.y].rgb : prev[k.y].rgb;
    vec3 e = fine ? suns[k.z].rgb : prev[k.z].rgb;
    vec3 g = fine ? suns[k.w].rgb : prev[k.w].rgb;
    precise vec3 top = a * (1.0 - f.x) + b * f.x;
    precise vec3 bottom = e * (1.0 - f.x) + g * f.x;
    precise vec3 r = top * (1.0 - f.y) + bottom * f.y;
    return r;
}

vec3 light_at(uvec4 n) {
    uint id = n.y & ~FRONT;
    if (id >= pc.grid.z) {
        return prev[id].rgb;
    }
    vec2 at = vec2(uintBitsToFloat(n.z), uintBitsToFloat(n.w));
    precise vec3 r = bilinear(false, pc.grid.xy, at);
    if (pc.view.w == 0u) {
        return r;
    }
    precise float k = float(pc.view.w);
    precise vec2 fine_at = (at + 0.5) * k - 0.5;
    precise vec3 sum = r + bilinear(true, pc.grid.xy * pc.view.w, fine_at);
    return sum;
}

// Counts one fragment of `to` for `sign` (0: +v, 1: −v) and adds what it sees.
void receive(uint to, uint sign, bool sees, uvec4 from) {
    atomicAdd(sums[to * WORDS + 12u + sign], 1u);
    if (!sees) {
        return;
    }
    precise vec3 v = albedo[from.y & ~FRONT].rgb * light_at(from);
    for (uint c = 0u; c < 3u; c++) {
        precise float scaled = clamp(v[c], 0.0, 4095.0) * UNIT + 0.5;
        uint x = uint(scaled);
        if (x == 0u) {
            continue;
        }
        uint k = to * WORDS + sign * 6u + c * 2u;
        uint old = atomicAdd(sums[k], x);
        if (old > 0xFFFFFFFFu - x) {
            atomicAdd(sums[k + 1u], 1u);
        }
    }
}

bool front(uvec4 n) { return (n.y & FRONT) != 0u; }
bool surface(uvec4 n) { return (n.y & ~FRONT) != BLOCKER; }

void main() {
    uint n = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x
        + gl_LocalInvocationID.x;
    if (n >= pc.view.x * pc.view.y) {
        return;
    }
    uint px = (n / pc.view.x) * pc.grid.w + n % pc.view.x;
    uvec4 list[MAX_LIST];
    uint len = 0u;
    bool long_list = false;
    for (uint i = heads[px]; i != 0xFFFFFFFFu && i < pc.view.z; i = next[i]) {
        if (len == MAX_LIST) {
            long_list = true;
            break;
        }
        // Insertion by (depth, word): a total order, whatever order the list was built in.
        uvec4 v = nodes[i];
        uint j = len;
        while (j > 0u && (list[j - 1u].x > v.x || (list[j - 1u].x == v.x && list[j - 1u].y > v.y))) {
            list[j] = list[j - 1u];
            j--;
        }
        list[j] = v;
        len++;
    }
    if (long_list) {
        atomicAdd(long_lists, 1u);
    }
    uint received = 0u;
    for (uint i = 0u; i < len; i++) {
        uvec4 a = list[i];
        if (!surface(a)) {
            continue;
        }
        uint id = a.y & ~FRONT;
        if (front(a)) {
            bool sees = i > 0u && surface(list[i - 1u]) && !front(list[i - 1u]);
            received += sees ? 1u : 0u;
            receive(id, 1u, sees, sees ? list[i - 1u] : a);
        } else {
            bool sees = i + 1u < len && surface(list[i + 1u]) && front(list[i + 1u]);
            received += sees ? 1u : 0u;
            receive(id, 0u, sees, sees ? list[i + 1u] : a);
        }
    }
    if (received > 0u) {
        uint old = atomicAdd(pairs_lo, received);
        if (old > 0xFFFFFFFFu - received) {
            atomicAdd(pairs_hi, 1u);
        }
    }
}
